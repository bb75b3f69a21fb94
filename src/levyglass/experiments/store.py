"""The results store: one netCDF file per finished task, safe against ``kill -9``.

Why this module exists: a paper-scale sweep runs for days on many machines.  Whatever
happens to the run -- a killed driver, a lost worker, a full queue -- the finished tasks
must stay finished, the store must never be left half-written, and rerunning the same
command must pick up exactly where it stopped.  The store also refuses to mix the
results of two different configurations in one directory.

Layout of a store directory::

    config.json       the sweep's resolved configuration, root seed, config hash, version
    tasks.json        the full task list (kind, key, params), for ``levyglass status``
    tasks/<key>.nc    one netCDF4 file (engine h5netcdf) per finished task
    tasks/<key>.nc.sig  its keyed checksum: HMAC-SHA256 under the store's key of the
                      task key, the config hash and the file's SHA-256
    .key              the store's secret key (32 random bytes in hex, mode 0600; not
                      to be shared or committed)
    runlog.jsonl      append-only log: wall times, host, worker (never in the results)
    .lock             held (flock) by the sweep writing to the store; the kernel drops it
                      when that process dies

Every task file is written to a temporary file in ``tasks/``, flushed with ``fsync`` and
renamed over its final name with ``os.replace``, so a file at its final name is complete;
a damaged one (it does not open, or lacks the completion attribute) is treated as not
done, with a warning, and the task reruns.  A task file's attributes are ``key``,
``kind``, ``params`` (JSON), ``seed``, ``root_seed``, ``config_hash``,
``levyglass_version``, ``format`` and ``format_version``.  No timestamps are written
(HDF5 object time tracking is off -- h5py's default, checked on every write), so the same
task gives a bit-identical file whichever worker ran it and whenever.  Nothing is ever
loaded with pickle.

A task counts as done only when its file carries a valid keyed checksum: a file the run did
not write (planted in ``tasks/``, copied from another store, edited) is not counted, with a
warning, and its task reruns.  The key never leaves the machine that writes the store (the
driver signs the bytes a worker sends).  A store made before keyed checksums (no ``.key``)
is read as it is; the first run that writes to it makes its key and signs the files that
pass the checks then.  A store read without its key (a copy without ``.key``, e.g. from
git) is read unsigned.
"""

from __future__ import annotations

import contextlib
import hashlib
import hmac
import io
import json
import logging
import os
import re
import secrets
import socket
import time
import warnings
from pathlib import Path

import numpy as np

from .. import __version__
from .._files import TMP_MARK, atomic_path, atomic_write, os_reason
from .._json import json_default as _json_default

__all__ = ["Store", "open_store", "config_hash", "safe_name", "encode_result", "STORE_FORMAT",
           "TASK_FORMAT", "FORMAT_VERSION"]

log = logging.getLogger(__name__)

STORE_FORMAT = "levyglass-store"
TASK_FORMAT = "levyglass-task"
FORMAT_VERSION = 1
_COMPLETE_ATTR = "levyglass_complete"
#: The store's secret key file and the suffix of a task file's keyed checksum.
KEY_FILE = ".key"
SIG_SUFFIX = ".sig"
_SAFE = re.compile(r"[^A-Za-z0-9._=,-]")


def _canonical(obj) -> str:
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), allow_nan=False, default=_json_default)



def config_hash(config: dict) -> str:
    """SHA-256 of the canonical JSON of ``config`` (sorted keys, no whitespace)."""
    return hashlib.sha256(_canonical(config).encode("utf-8")).hexdigest()


def safe_name(key: str) -> str:
    """A file name for a task key, one to one: ``/`` becomes ``+``; characters other than
    letters, digits and ``. _ = , -`` (``+`` and ``%`` included) are percent-encoded;
    names over 180 characters are cut and given a hash suffix."""
    out = []
    for ch in key:
        if ch == "/":
            out.append("+")
        elif _SAFE.match(ch):
            out.append("".join(f"%{b:02X}" for b in ch.encode("utf-8")))
        else:
            out.append(ch)
    s = "".join(out)
    if s.startswith("."):
        s = "%2E" + s[1:]
    if len(s) > 180:
        s = s[:160] + "-" + hashlib.sha256(key.encode()).hexdigest()[:16]
    return s


def encode_result(kind: str, key: str, params: dict, ds, *, seed: int, root_seed, config_hash: str) -> bytes:
    """The netCDF4 bytes of a task's result file (run where the task ran).

    The dataset's own attributes and encodings are dropped and the task's attributes set
    (``Conventions``, ``key``, ``kind``, ``params`` as JSON, ``seed``, ``root_seed``,
    ``config_hash``, ``levyglass_version``, ``format``, ``format_version`` and a completion
    mark); variables without ``units``/``long_name`` get them (:func:`levyglass._cf.describe`).  Files
    are always made this one way (in memory, h5netcdf), so equal inputs give equal bytes
    on the same software stack; HDF5 time tracking is checked to be off.
    """
    import h5py

    from .._cf import CONVENTIONS, KIND_VARIABLES, describe

    ds = ds.copy()
    ds.attrs = {}
    for v in ds.variables.values():
        v.encoding = {}
    describe(ds, KIND_VARIABLES.get(kind))
    ds.attrs.update({
        "Conventions": CONVENTIONS,
        "format": TASK_FORMAT,
        "format_version": np.int64(FORMAT_VERSION),
        "key": key,
        "kind": kind,
        "params": _canonical(params),
        "seed": np.int64(seed),
        "root_seed": np.int64(-1 if root_seed is None else root_seed),
        "config_hash": config_hash,
        "levyglass_version": __version__,
        _COMPLETE_ATTR: np.int64(1),
    })
    import dask

    # on a Dask worker xarray would take a cluster-wide lock named after the in-memory
    # file (and fail); the dataset is in memory, so a local lock is right
    with dask.config.set(scheduler="synchronous"):
        data = bytes(ds.to_netcdf(engine="h5netcdf", format="NETCDF4"))
    with h5py.File(io.BytesIO(data), "r") as h:  # no timestamps: results must be bit-reproducible
        for name, obj in h.items():
            if isinstance(obj, h5py.Dataset) and obj.id.get_create_plist().get_obj_track_times():
                raise RuntimeError(f"HDF5 time tracking is on for {name}; results would not be "
                                   "bit-reproducible")
    return data


def open_store(path) -> "Store":
    """Open the results store at ``path`` to read it, whatever its configuration.

    ``path`` is a store directory (it holds ``config.json``), or a directory holding exactly
    one store, as ``levyglass reproduce --out DIR`` makes under ``DIR/store``.

    Examples
    --------
    >>> import levyglass as lg
    >>> st = lg.open_store("results/quick/store")                    # doctest: +SKIP
    >>> ds = st.results("transmit")                                   # doctest: +SKIP
    >>> T = ds["transmitted"] / ds["n_rays"]                          # doctest: +SKIP
    >>> hist = ds["time_hist"].sel(side="transmitted")                # doctest: +SKIP
    >>> one = st.results("transmit", where={"alpha": 1.0}, merge="sample")  # doctest: +SKIP
    >>> st.collect("results.nc")                                      # doctest: +SKIP

    ``results(kind)`` returns an ``xarray.Dataset`` with one entry per task along ``task``
    (``T`` above has one value per task), the task parameters (``alpha``, ``r_max``,
    ``mfp``, ``sample``, ``batch``, ``key``, ...) as coordinates along ``task``, and the
    variables of :mod:`levyglass.transport.results` with CF ``units``, ``long_name`` and
    ``bounds``; ``merge="batch"`` or ``"sample"`` sums the tasks of one packing sample or
    of all samples.  :meth:`Store.collect` writes every kind into one netCDF file.
    """
    d = Path(path)
    if not (d / "config.json").is_file() and d.is_dir():
        found = sorted(q for q in d.iterdir() if (q / "config.json").is_file())
        if len(found) == 1:
            d = found[0]
        elif found:
            raise ValueError(f"{path} holds {len(found)} stores ({', '.join(q.name for q in found)}); "
                             "name one")
    return Store.load(d)


class StoreWriteError(OSError, ValueError):
    """A result could not be written (full disk, ...): an ``OSError`` that is also a
    ``ValueError``, so the CLI shows it as one line; the store is left as it was."""

    def __str__(self):
        return str(self.args[0]) if self.args else ""


class Store:
    """A results store in a directory; open it with :meth:`Store.open`.

    Attributes
    ----------
    path : Path
        The store directory.
    config : dict
        The resolved configuration it was made with.
    hash : str
        :func:`config_hash` of ``config``.
    seed : int or None
        The root seed (``config["seed"]`` when present).
    """

    def __init__(self, path: Path, meta: dict):
        self.path = Path(path)
        self.meta = meta
        self.config = meta["config"]
        self.hash = meta["config_hash"]
        self.seed = self.config.get("seed") if isinstance(self.config, dict) else None
        self._tasks = None
        self._key = self._read_key()

    # ------------------------------------------------------------------ keyed checksums
    def _read_key(self) -> bytes | None:
        f = self.path / KEY_FILE
        if not f.is_file():
            return None
        try:
            key = bytes.fromhex(f.read_text(encoding="ascii").strip())
        except (OSError, ValueError, UnicodeDecodeError) as e:
            raise ValueError(f"{f}: the store's key is unreadable ({e})") from None
        if len(key) < 16:
            raise ValueError(f"{f}: the store's key is too short ({len(key)} bytes)")
        return key

    def _make_key(self) -> None:
        """Create the store's key (once) and sign the task files that pass the checks."""
        f = self.path / KEY_FILE
        try:
            fd = os.open(f, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
        except FileExistsError:  # made meanwhile by another process opening the store
            self._key = self._read_key()
            return
        except OSError as e:
            raise ValueError(f"{f}: cannot make the store's key ({os_reason(e)})") from None
        with os.fdopen(fd, "w", encoding="ascii") as out:
            out.write(secrets.token_hex(32) + "\n")
            out.flush()
            os.fsync(out.fileno())
        unsigned = self.done_keys()  # read while the store is still unsigned
        self._key = self._read_key()
        for key in sorted(unsigned):
            self._sign(key, self.task_path(key).read_bytes())
        if unsigned:
            log.info("%s: made the store's key and signed its %d task files", self.path, len(unsigned))

    def _tag(self, key: str, data: bytes) -> str:
        msg = f"{key}\n{self.hash}\n{hashlib.sha256(data).hexdigest()}".encode("utf-8")
        return hmac.new(self._key, msg, hashlib.sha256).hexdigest()

    def _sign(self, key: str, data: bytes) -> None:
        path = self.task_path(key)
        atomic_write(path.with_name(path.name + SIG_SUFFIX), self._tag(key, data) + "\n")

    def _signed(self, key: str, f: Path) -> bool:
        """Whether task file ``f`` of task ``key`` carries this store's keyed checksum (True
        for a store without a key)."""
        if self._key is None:
            return True
        sig = f.with_name(f.name + SIG_SUFFIX)
        try:
            tag = sig.read_text(encoding="ascii").strip()
            data = f.read_bytes()
        except (OSError, UnicodeDecodeError):
            return False
        return hmac.compare_digest(tag, self._tag(key, data))

    # ------------------------------------------------------------------ opening
    @classmethod
    def open(cls, directory, config: dict, *, tasks=None) -> "Store":
        """Create a store in ``directory``, or reopen the one there if made by ``config``.

        Parameters
        ----------
        directory : path
            Created if missing.  An existing directory must be empty or hold a store.
        config : dict
            The resolved configuration (JSON-ready; include the root seed and the task
            list's digest, as :func:`levyglass.run_sweep` does).
        tasks : list of Task, optional
            The tasks of the sweep, written to ``tasks.json`` when the store is created
            (used by :meth:`status`).

        Raises
        ------
        ValueError
            If the directory holds something other than a store, or a store made by a
            different configuration (results are never mixed).
        """
        path = Path(directory)
        if path.exists() and not path.is_dir():
            raise ValueError(f"{path} exists and is not a directory")
        h = config_hash(config)
        cfg_file = path / "config.json"
        if cfg_file.is_file():
            meta = cls._read_meta(path)
            if meta["config_hash"] != h or config_hash(meta["config"]) != h:
                raise ValueError(
                    f"{path} holds a store made by a different configuration (hash "
                    f"{meta['config_hash'][:12]}, this one {h[:12]}); use another --out directory")
            if meta.get("levyglass_version") != __version__:
                log.warning("%s was made by levyglass %s, this is %s", path,
                            meta.get("levyglass_version"), __version__)
            store = cls(path, meta)
            (path / "tasks").mkdir(exist_ok=True)
            if store._key is None:
                store._make_key()
            if tasks is not None and not (path / "tasks.json").is_file():
                store._write_tasks(tasks)
            log.info("reopened store %s (%d tasks done)", path, len(store.done_keys()))
            return store
        if path.exists():
            foreign = [p.name for p in path.iterdir()]
            if foreign:
                raise ValueError(f"{path} exists and is not a levyglass store (it holds "
                                 f"{', '.join(sorted(foreign)[:3])}{', ...' if len(foreign) > 3 else ''}); "
                                 "use an empty or new directory")
        try:
            path.mkdir(parents=True, exist_ok=True)
            (path / "tasks").mkdir(exist_ok=True)
        except OSError as e:
            raise ValueError(f"cannot create store directory {path}: {e.strerror or e}") from None
        meta = {"format": STORE_FORMAT, "format_version": FORMAT_VERSION, "config_hash": h,
                "levyglass_version": __version__, "config": json.loads(_canonical(config))}
        store = cls(path, meta)
        store._make_key()
        if tasks is not None:
            store._write_tasks(tasks)
        # config.json last: a directory with config.json is a store with its task list
        atomic_write(cfg_file, json.dumps(meta, sort_keys=True, indent=1) + "\n")
        log.info("created store %s (config %s)", path, h[:12])
        return store

    @classmethod
    def load(cls, directory) -> "Store":
        """Open an existing store read-side, whatever its configuration (for ``status``)."""
        path = Path(directory)
        if not (path / "config.json").is_file():
            raise ValueError(f"{path} is not a levyglass store (no config.json)")
        return cls(path, cls._read_meta(path))

    @staticmethod
    def _read_meta(path: Path) -> dict:
        try:
            meta = json.loads((path / "config.json").read_text(encoding="utf-8"))
        except (OSError, json.JSONDecodeError) as e:
            raise ValueError(f"{path}/config.json is not readable ({e})") from None
        if not isinstance(meta, dict) or meta.get("format") != STORE_FORMAT:
            raise ValueError(f"{path} is not a levyglass store (config.json has another format)")
        if meta.get("format_version") != FORMAT_VERSION:
            raise ValueError(f"{path}: store format version {meta.get('format_version')} is not "
                             f"supported (this is {FORMAT_VERSION})")
        return meta

    def _write_tasks(self, tasks) -> None:
        atomic_write(self.path / "tasks.json",
                           json.dumps([t.to_dict() for t in tasks], sort_keys=True) + "\n")
        self._tasks = list(tasks)

    def tasks(self) -> list:
        """The sweep's task list from ``tasks.json`` (empty if none was recorded)."""
        if self._tasks is None:
            from .tasks import Task

            f = self.path / "tasks.json"
            if not f.is_file():
                return []
            try:
                self._tasks = [Task.from_dict(d) for d in json.loads(f.read_text(encoding="utf-8"))]
            except (json.JSONDecodeError, KeyError, TypeError) as e:
                raise ValueError(f"{f} is damaged ({e})") from None
        return self._tasks

    # ------------------------------------------------------------------ task files
    def task_path(self, key: str) -> Path:
        """Where the result of task ``key`` lives."""
        return self.path / "tasks" / (safe_name(key) + ".nc")

    def _check_file(self, f: Path):
        """The key of a complete task file of this store, or None (with a warning)."""
        import h5py

        try:
            with h5py.File(f, "r") as h:
                a = h.attrs
                ok = (_int(a.get(_COMPLETE_ATTR, 0)) == 1 and _str(a.get("format")) == TASK_FORMAT
                      and _str(a.get("config_hash")) == self.hash)
                key = _str(a.get("key")) if ok else None
        except Exception as e:  # noqa: BLE001 - h5py raises OSError, KeyError, ...
            warnings.warn(f"{f}: damaged task file ({type(e).__name__}: {e}); the task will rerun",
                          RuntimeWarning, stacklevel=3)
            log.warning("%s: damaged task file; the task will rerun", f)
            return None
        if key is None or self.task_path(key) != f:
            warnings.warn(f"{f}: incomplete or foreign task file; the task will rerun",
                          RuntimeWarning, stacklevel=3)
            log.warning("%s: incomplete or foreign task file; the task will rerun", f)
            return None
        if not self._signed(key, f):
            warnings.warn(f"{f}: not signed with this store's key (a file this store's runs did "
                          "not write); the task will rerun", RuntimeWarning, stacklevel=3)
            log.warning("%s: not signed with this store's key; the task will rerun", f)
            return None
        return key

    def done_keys(self) -> set[str]:
        """Keys of the tasks whose result files are complete.

        Every file is opened and checked; leftover temporary files (from a killed run)
        are ignored and removed.
        """
        d = self.path / "tasks"
        done = set()
        if not d.is_dir():
            return done
        for f in sorted(d.iterdir()):
            if f.name.startswith("."):
                if TMP_MARK in f.name and not _pid_alive(f.name.rsplit("-", 1)[-1]):
                    try:
                        f.unlink()
                    except OSError:
                        pass
                continue
            if f.suffix != ".nc":
                continue
            k = self._check_file(f)
            if k is not None:
                done.add(k)
        return done

    def write(self, task, ds, *, seed: int, params: dict | None = None) -> Path:
        """Write ``ds`` as the result of ``task`` (atomically; replaces an earlier file).

        Parameters
        ----------
        task : Task
        ds : xarray.Dataset
            Accumulators; its own attributes are dropped and replaced by the task's.
        seed : int
            The task seed it was computed with.
        params : dict, optional
            The resolved parameters it ran with (default ``task.params``).
        """
        data = encode_result(task.kind, task.key, task.params if params is None else params, ds,
                             seed=seed, root_seed=self.seed, config_hash=self.hash)
        return self.write_bytes(task.key, data)

    def write_bytes(self, key: str, data: bytes) -> Path:
        """Store the netCDF bytes of task ``key`` made by :func:`encode_result` (on a
        worker): checked, written to a temporary file, fsync'ed and renamed into place."""
        import h5py

        try:
            with h5py.File(io.BytesIO(data), "r") as h:
                a = h.attrs
                ok = (_str(a.get("key")) == key and _str(a.get("config_hash")) == self.hash
                      and _int(a.get(_COMPLETE_ATTR, 0)) == 1)
        except Exception as e:  # noqa: BLE001
            raise ValueError(f"task {key}: the result is not a readable netCDF file ({e})") from None
        if not ok:
            raise ValueError(f"task {key}: the result belongs to another task or store")
        path = self.task_path(key)
        try:
            atomic_write(path, data)
            if self._key is not None:
                self._sign(key, data)
        except OSError as e:
            raise StoreWriteError(f"{path}: cannot write the result of task {key} ({os_reason(e)}); "
                                  f"the {len(self.done_keys()) if path.parent.is_dir() else 0} "
                                  "results stored so far are intact: fix that and rerun the same "
                                  "command to resume") from None
        return path

    def read(self, key: str):
        """The result of task ``key`` as an in-memory ``xarray.Dataset`` (with attrs):
        transport results in the CF layout of :mod:`levyglass.transport.results`, every
        variable with ``units`` and ``long_name``."""
        import xarray as xr

        f = self.task_path(key)
        if not f.is_file():
            raise ValueError(f"task {key} is not done in {self.path}")
        if self._check_file(f) is None:
            raise ValueError(f"{f}: damaged task file")
        with xr.open_dataset(f, engine="h5netcdf") as ds:
            out = ds.load()
        return _layout(out)

    @contextlib.contextmanager
    def lock(self):
        """Hold the store's run lock (``.lock``, ``flock``) while a sweep writes to it.

        A second sweep on the same store is refused with ``ValueError`` instead of
        duplicating the work.  The kernel drops the lock when the process dies, even by
        ``kill -9``, so a crashed run never leaves the store locked.
        """
        import fcntl

        f = open(self.path / ".lock", "a+", encoding="utf-8")
        try:
            try:
                fcntl.flock(f.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                f.seek(0)
                holder = f.read().strip() or "another process"
                raise ValueError(f"{self.path} is in use by another levyglass sweep ({holder}); "
                                 "wait for it or stop it") from None
            f.seek(0)
            f.truncate()
            f.write(f"pid {os.getpid()} on {socket.gethostname()}\n")
            f.flush()
            yield self
        finally:
            f.close()

    def log_event(self, event: str, **fields) -> None:
        """Append one JSON line to ``runlog.jsonl`` (wall times, host and so on)."""
        rec = {"event": event, "time": time.time(), "host": socket.gethostname(), "pid": os.getpid(), **fields}
        with open(self.path / "runlog.jsonl", "a", encoding="utf-8") as f:
            f.write(json.dumps(rec, sort_keys=True, default=_json_default) + "\n")

    def runlog(self) -> list[dict]:
        """The run log's records (a torn last line from a kill is skipped)."""
        f = self.path / "runlog.jsonl"
        if not f.is_file():
            return []
        out = []
        for line in f.read_text(encoding="utf-8").splitlines():
            try:
                out.append(json.loads(line))
            except json.JSONDecodeError:
                continue
        return out

    # ------------------------------------------------------------------ summaries
    def status(self) -> dict:
        """What is done and what is left.

        Returns
        -------
        dict
            ``{"path", "config_hash", "seed", "done", "total", "left",
            "kinds": {kind: {"done", "total", "left"}}}``; ``total`` counts the recorded
            task list (done tasks not in it are counted too).
        """
        done = self.done_keys()
        tasks = self.tasks()
        kinds: dict[str, dict] = {}
        known = set()
        for t in tasks:
            k = kinds.setdefault(t.kind, {"done": 0, "total": 0})
            k["total"] += 1
            k["done"] += t.key in done
            known.add(t.key)
        for key in done - known:
            k = kinds.setdefault(key.split("/", 1)[0], {"done": 0, "total": 0})
            k["done"] += 1
            k["total"] += 1
        for k in kinds.values():
            k["left"] = k["total"] - k["done"]
        n_done = sum(k["done"] for k in kinds.values())
        n_total = sum(k["total"] for k in kinds.values())
        return {"path": str(self.path), "config_hash": self.hash, "seed": self.seed, "done": n_done,
                "total": n_total, "left": n_total - n_done, "kinds": dict(sorted(kinds.items()))}

    def results(self, kind: str | None = None, *, merge: str | None = None, where: dict | None = None):
        """The finished results, concatenated along a ``task`` dimension.

        Each task contributes one entry along ``task``; its scalar parameters (packing
        parameters, ``mfp``, ``sample``, ``batch``, ...) become coordinates along ``task``
        (unless a result variable has the same name, as ``n_rays`` does), and so do
        ``key`` and ``n_tasks`` (tasks merged into the entry).  Tasks are in key order.

        Parameters
        ----------
        kind : str, optional
            One kind; ``None`` gives ``{kind: Dataset}`` for every kind in the store.
        merge : {None, "batch", "sample"}
            ``"batch"`` sums the data variables of tasks that differ only in ``batch``
            (the accumulators of one packing sample); ``"sample"`` sums over batches and
            samples.  Summing is exact for counts and sums; coordinates must agree.

        Raises
        ------
        ValueError
            If tasks of the kind have different coordinates (e.g. histogram bins) and
            cannot be concatenated.
        where : dict, optional
            Keep only tasks whose (flattened) parameters have these values, e.g.
            ``{"alpha": 1.0, "r_max": 50}``.
        """

        done = sorted(self.done_keys())
        by_kind: dict[str, list] = {}
        for key in done:
            ds = self.read(key)
            if where:
                flat = _flat_params(ds.attrs["params"])
                if any(flat.get(k) != v for k, v in where.items()):
                    continue
            by_kind.setdefault(ds.attrs["kind"], []).append(ds)
        if kind is None:
            return {k: self._concat(k, v, merge) for k, v in sorted(by_kind.items())}
        if kind not in by_kind:
            raise ValueError(f"no finished {kind!r} tasks in {self.path}")
        return self._concat(kind, by_kind[kind], merge)

    def collect(self, path, *, merge: str | None = None) -> Path:
        """Write every kind of finished result into one netCDF4 file, one group per kind.

        Group ``<kind>`` holds :meth:`results` ``(kind, merge=merge)``; the root group's
        attributes give the store (``config`` as JSON, ``config_hash``, ``seed``, ``kinds``).
        Read a kind back with ``xarray.open_dataset(path, group="transmit")``, or every kind
        with ``xarray.open_datatree(path)``.  The file is written atomically (temporary file,
        then rename); a path that cannot be written is a ``ValueError`` naming it.

        Returns
        -------
        Path
            ``path``.
        """
        import xarray as xr

        from .._cf import CONVENTIONS
        res = self.results(merge=merge)
        if not res:
            raise ValueError(f"{self.path}: no finished tasks to collect")
        path = Path(path)
        root = xr.Dataset(attrs={
            "Conventions": CONVENTIONS,
            "title": f"levyglass results store {self.path.name}",
            "kinds": " ".join(res), "merge": str(merge), "config_hash": self.hash,
            "seed": json.dumps(self.seed), "config": _canonical(self.config),
            "levyglass_version": __version__,
            "comment": "one group per task kind: xarray.open_dataset(path, group=kind)"})
        try:
            with atomic_path(path) as tmp:
                root.to_netcdf(tmp, mode="w", engine="h5netcdf")
                for kind, ds in res.items():
                    _writable(ds).to_netcdf(tmp, mode="a", group=kind, engine="h5netcdf")
        except OSError as e:
            raise ValueError(f"{path}: cannot write the collected results ({os_reason(e)})") from None
        return path

    @staticmethod
    def _concat(kind, dsets, merge):
        import xarray as xr

        if merge not in (None, "batch", "sample"):
            raise ValueError(f"merge must be None, 'batch' or 'sample', got {merge!r}")
        rows = []
        for ds in dsets:
            flat = _flat_params(ds.attrs["params"])
            flat.pop("packing_seed", None) if merge else None
            rows.append((ds.attrs["key"], flat, ds.copy()))
        names = sorted({k for _, flat, _ in rows for k in flat})
        drop = {"batch"} if merge == "batch" else ({"batch", "sample"} if merge == "sample" else set())
        names = [n for n in names if n not in drop]
        groups: dict = {}
        for key, flat, ds in rows:
            gk = tuple(_format_group(flat.get(n)) for n in names) if merge else key
            groups.setdefault(gk, []).append((key, flat, ds))
        out = []
        for members in groups.values():
            key, flat, ds = members[0]
            ds.attrs = {}
            for okey, _, other in members[1:]:
                ds = _add(ds, other, f"{kind} tasks {key} and {okey}")
            # parameters become coordinates, except where a result variable has the name
            # (``n_rays`` the parameter is per task; the variable is the merged count)
            coords = {n: (np.nan if flat.get(n) is None else flat.get(n)) for n in names
                      if n not in ds.variables and n not in ds.dims}
            coords["key"] = key if not merge else "+".join(m[0] for m in members)
            coords["n_tasks"] = len(members)
            out.append(ds.expand_dims("task").assign_coords({n: ("task", [v]) for n, v in coords.items()}))
        out = [_snapped(ds, out[0]) for ds in out]
        try:
            res = xr.concat(out, dim="task", join="exact", combine_attrs="drop_conflicts")
        except ValueError as e:
            raise ValueError(f"{kind} tasks with different coordinates cannot be concatenated ({e})") from None
        from .._cf import CONVENTIONS, KIND_VARIABLES, describe

        res.attrs = {"Conventions": CONVENTIONS, "title": f"levyglass results: {kind} tasks",
                     "kind": kind, "merge": str(merge)}
        res["key"].attrs.update(long_name="task key" if not merge else "keys of the tasks summed, joined by +")
        return describe(res, KIND_VARIABLES.get(kind))


def _same_coord(a, b) -> bool:
    """Coordinates equal, or float ones equal to 1e-12 (bin edges and times computed on
    another machine, or by an earlier version, may differ in the last bits: same bins)."""
    if a.equals(b):
        return True
    if a.dims != b.dims or a.shape != b.shape or a.dtype.kind != "f" or b.dtype.kind != "f":
        return False
    return bool(np.allclose(a.values, b.values, rtol=1e-12, atol=0.0, equal_nan=True))


def _snapped(ds, ref):
    """``ds`` with the float coordinates it shares with ``ref`` that equal them to 1e-12
    (:func:`_same_coord`) replaced by ``ref``'s, so that an exact join aligns them."""
    fix = {c: ref[c].variable for c in ds.coords
           if c in ref.coords and "task" not in ds[c].dims
           and not ds[c].equals(ref[c]) and _same_coord(ds[c], ref[c])}
    return ds.assign_coords(fix) if fix else ds


def _add(a, b, what):
    """``a + b`` for accumulator datasets whose coordinates and variables agree (float
    coordinates to 1e-12: :func:`_same_coord`; the sum takes ``a``'s)."""
    if set(a.data_vars) != set(b.data_vars) or set(a.coords) != set(b.coords):
        raise ValueError(f"{what} hold different variables and cannot be merged")
    for c in a.coords:
        if not _same_coord(a[c], b[c]):
            raise ValueError(f"{what} have different coordinate {c!r} and cannot be merged")
    b = _snapped(b, a)
    out = a.copy()
    for v in a.data_vars:
        out[v] = (a[v] + b[v]).assign_attrs(a[v].attrs)
    return out


def _layout(ds):
    """A task file's dataset as :meth:`Store.read` gives it: ``params`` parsed, bounds
    variables as coordinates, CF attributes on every variable."""
    from .._cf import KIND_VARIABLES, describe

    ds.attrs.pop("_NCProperties", None)
    ds.attrs["params"] = json.loads(ds.attrs["params"])
    kind = _str(ds.attrs.get("kind"))
    bnds = [str(v.attrs["bounds"]) for v in ds.variables.values() if "bounds" in v.attrs]
    ds = ds.set_coords([b for b in bnds if b in ds.data_vars])
    return describe(ds, KIND_VARIABLES.get(kind))


def _writable(ds):
    """``ds`` with every object (string) variable made of strings only (a parameter that
    some tasks lack is NaN in the others: it becomes "")."""
    ds = ds.copy()
    for name, v in list(ds.variables.items()):
        if v.dtype == object:
            vals = ["" if x is None or (isinstance(x, float) and x != x) else str(x)
                    for x in np.asarray(v.values).ravel()]
            arr = np.asarray(vals, dtype=object).reshape(v.shape)
            ds[name] = v.copy(data=arr)
    return ds


def _format_group(v):
    return json.dumps(v, sort_keys=True)


def _flat_params(params: dict) -> dict:
    """Scalar parameters, flattened: ``pack`` and ``options`` entries at top level."""
    out = {}
    for k, v in params.items():
        if isinstance(v, dict):
            for k2, v2 in v.items():
                if not isinstance(v2, (dict, list)):
                    out[k2] = v2
        elif not isinstance(v, list):
            out[k] = v
    return out


def _int(v) -> int:
    return int(np.asarray(v).ravel()[0])


def _str(v):
    if isinstance(v, bytes):
        return v.decode()
    if isinstance(v, np.ndarray) and v.size == 1:
        v = v.item()
        return v.decode() if isinstance(v, bytes) else str(v)
    return None if v is None else str(v)


def _pid_alive(s: str) -> bool:
    try:
        pid = int(s)
    except ValueError:
        return False
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True
