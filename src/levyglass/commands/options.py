"""The option vocabulary shared by every ``levyglass`` command: one name, one meaning.

Why this module exists: the same word must mean the same thing in every command, and a
bad value must be answered in the words the user typed.  Here live

* :class:`Count`, the type of every integer count (``--rays 1e5``, ``--walkers 1_000``);
* :class:`LazyChoice`, a ``click.Choice`` whose values are the library's own constants
  (``BOUNDARIES``, ``METHODS``, ``STRATEGIES``, ``INJECTIONS``...), read when first needed
  so that ``levyglass --help`` does not import the kernels;
* :func:`out_option` (``-o/--out``, every output path), :func:`threads_option`
  (``--threads``: threads inside this process; ``--workers`` names Dask worker processes,
  in ``sweep`` and ``reproduce`` only) and :data:`RS_HELP` (the paper's R_S);
* :class:`Command` and :class:`Group`: a ``ValueError`` raised by the API while a command
  runs is reworded so that it names the option (``--rays``), not the API parameter
  (``n_rays``); :data:`API_NAMES` maps the parameters whose names differ.
"""

from __future__ import annotations

import functools
import importlib
import re
from decimal import Decimal, InvalidOperation

import click

__all__ = ["API_NAMES", "MAX_PARALLEL", "Command", "Count", "Group", "LazyChoice", "RS_HELP", "cli_words",
           "out_option", "threads_option", "transport_options"]

#: The paper's R_S (one definition for ``pack``, ``geometry`` and the sweeps).
RS_HELP = "R_S: the slab thickness is Lx = R_S · r_max (the paper's definition)."

#: API parameter names of a CLI option whose own name differs: option name -> API names.
#: Every other option is called as its API parameter (``--r-max`` is ``r_max``).
API_NAMES = {
    "rays": ("n_rays",),
    "walkers": ("n_walkers",),
    "threads": ("workers",),
    "workers": ("n_workers",),
    "fmt": ("format",),
}

#: A count written with more digits than this is refused before it is converted.
_MAX_DIGITS = 40

#: Most threads (``--threads``) or worker processes (``--workers``) one command may ask for:
#: more than any one machine has cores, so a larger number is a slip (``1e20``), refused.
MAX_PARALLEL = 1024


def _interval(lo, hi) -> str:
    return f"[{'-inf' if lo is None else lo}, {'inf' if hi is None else hi}]"


class Count(click.ParamType):
    """An integer count: ``100000``, ``1e5``, ``1_000_000`` and ``2.0`` are accepted;
    ``1.5``, ``1e-3``, ``nan`` and values outside ``[min, max]`` are refused naming the
    option and the allowed range."""

    name = "integer"

    def __init__(self, min: int | None = 1, max: int | None = None):
        self.min = min
        self.max = max

    def __repr__(self) -> str:
        return f"Count({self.min}, {self.max})"

    def convert(self, value, param, ctx):
        shown = repr(value) if len(str(value)) <= 60 else f"{str(value)[:20]!r}... ({len(str(value))} characters)"
        want = f"must be an integer in {_interval(self.min, self.max)}, got {shown}"
        if isinstance(value, int) and not isinstance(value, bool):
            v = value
        else:
            try:
                d = Decimal(str(value).strip())
            except InvalidOperation:
                d = None
            if d is None or not d.is_finite() or d != d.to_integral_value():
                self.fail(f"{want} (1e5, 100000 and 100_000 are integers)", param, ctx)
            if d.adjusted() >= _MAX_DIGITS:
                self.fail(want, param, ctx)
            v = int(d)
        if (self.min is not None and v < self.min) or (self.max is not None and v > self.max):
            self.fail(want, param, ctx)
        return v


class LazyChoice(click.Choice):
    """``click.Choice`` over a constant of the library, ``"module:NAME"`` (a tuple, or the
    keys of a dict), imported the first time the choices are needed."""

    def __init__(self, source: str, case_sensitive: bool = True):
        self._source = source
        self._loaded = None
        super().__init__((), case_sensitive=case_sensitive)

    @property
    def choices(self):
        if self._loaded is None:
            mod, name = self._source.split(":")
            self._loaded = tuple(getattr(importlib.import_module(mod), name))
        return self._loaded

    @choices.setter
    def choices(self, value):  # click.Choice.__init__ assigns (); the source decides
        pass


class _OptionalUntilRun(click.Option):
    """An option that is required, shown as such, but checked only when the command runs
    (its hidden old spelling may have given the value instead)."""

    def process_value(self, ctx, value):
        required, self.required = self.required, False
        try:
            return super().process_value(ctx, value)
        finally:
            self.required = required


def _alias(f, *, name, old, note):
    """Wrap command function ``f`` so that the value of its hidden option ``old``
    (keyword ``old``) goes to keyword ``name``; a one-line ``note`` on stderr when used."""

    @functools.wraps(f)
    def wrapper(*args, **kwargs):
        ctx = click.get_current_context()
        value = kwargs.pop(old)
        if value is not None:
            if kwargs.get(name) is not None:
                raise click.UsageError(f"give {_flag(ctx, name)} or its old name "
                                       f"--{old.split('__')[0]}, not both", ctx)
            if note:
                click.echo(f"levyglass: note: {note}", err=True)
            kwargs[name] = value
        for p in ctx.command.params:
            if p.name == name and p.required and kwargs.get(name) is None:
                raise click.MissingParameter(ctx=ctx, param=p)
        return f(*args, **kwargs)

    return wrapper


def _flag(ctx, name) -> str:
    for p in ctx.command.params:
        if p.name == name:
            return _long(p)
    return name


def out_option(*, help: str, required: bool = False, directory: bool = False,
               old_output: bool = False, default=None):
    """``-o/--out PATH``, the one name of an output path (``directory``: a directory to
    create).  ``old_output`` adds a hidden ``--output``, the option's former name."""
    from . import output_dir, output_path

    kind = (click.Path(file_okay=False) if directory else click.Path(dir_okay=False))
    check = output_dir if directory else output_path

    def deco(f):
        if old_output:
            f = _alias(f, name="out", old="output__old", note=None)
            f = click.option("--output", "output__old", type=kind, callback=check, default=None,
                             hidden=True)(f)
        f = click.option("-o", "--out", "out", cls=_OptionalUntilRun, type=kind, callback=check,
                         required=required, default=default, help=help)(f)
        return f

    return deco


def threads_option(f):
    """``--threads N``: threads inside this process (default: all cores); a hidden
    ``--workers``, its former name here, still works with a note on stderr."""
    f = _alias(f, name="threads", old="workers__old",
               note="--workers is --threads here (threads in this process); "
                    "--workers names Dask worker processes in sweep and reproduce")
    f = click.option("--workers", "workers__old", type=Count(min=1, max=MAX_PARALLEL), default=None,
                     hidden=True)(f)
    f = click.option("--threads", type=Count(min=1, max=MAX_PARALLEL), default=None,
                     help="Threads in this process (default: all cores).")(f)
    return f


def _long(p: click.Parameter) -> str:
    """The long flag of an option (``--r-max``), else its first name."""
    names = [o for o in p.opts if o.startswith("--")] or list(p.opts) or [p.name]
    return names[0]


def _vocabulary(command: click.Command) -> dict:
    """API parameter name -> option flag, for the visible options of ``command``."""
    words = {}
    for p in command.params:
        if not isinstance(p, click.Option) or p.hidden or p.name is None:
            continue
        flag = _long(p)
        for api in API_NAMES.get(p.name, ()):
            words.setdefault(api, flag)
        words[p.name] = flag
    return words


_LEAD = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*)(?=[\s=:,]|$)")


def cli_words(message: str, command: click.Command) -> str:
    """``message`` with its leading API parameter name replaced by the option of
    ``command`` that sets it (``n_rays must be ...`` -> ``--rays must be ...``)."""
    m = _LEAD.match(message)
    if m:
        flag = _vocabulary(command).get(m.group(1))
        if flag is not None:
            return flag + message[m.end():]
    return message


class Command(click.Command):
    """A command whose API errors name its options (see :func:`cli_words`)."""

    def invoke(self, ctx):
        try:
            return super().invoke(ctx)
        except ValueError as e:
            if type(e) is ValueError and len(e.args) == 1 and isinstance(e.args[0], str):
                e.args = (cli_words(e.args[0], self),)
            raise


class Group(click.Group):
    """The ``levyglass`` group: its commands are :class:`Command`, its subgroups ``Group``."""

    command_class = Command
    group_class = type


def transport_options(f):
    """``--mfp``, ``--seed``, ``--threads``, ``--json`` and ``-o/--out`` of ``transmit``,
    ``spread`` and ``steps``."""
    f = click.option("--mfp", type=float, default=1.0, show_default=True,
                     help="Scattering mean free path lambda (> 0, units of r_min).")(f)
    f = seed_option(f)
    f = threads_option(f)
    f = click.option("--json", "as_json", is_flag=True, help="Print one JSON object.")(f)
    f = out_option(old_output=True, help="Write the result as netCDF.")(f)
    return f


#: ``--seed``: the same type and range on every command (an integer >= 0, at most
#: 40 digits; ``1e5`` accepted like every count).
SEED = Count(min=0)


def seed_option(f=None, *, help: str = "Root seed (>= 0; default: fresh, recorded)."):
    """``--seed N``, the one spelling of a root seed on every command."""
    deco = click.option("--seed", type=SEED, default=None, help=help)
    return deco if f is None else deco(f)
