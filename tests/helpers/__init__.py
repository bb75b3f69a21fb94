"""Helper modules of the tests, importable as ``helpers.<module>`` (``tests/conftest.py``
puts ``tests/`` on the path):

* :mod:`helpers.naive` -- slow, obvious references (rejection packings, ray/disk geometry,
  the empty-slab transmission) that the fast paths are compared with;
* :mod:`helpers.cli_checks` -- running the CLI in this process and the one-line error check;
* :mod:`helpers.packings` -- the two small packings (``SLAB``, ``BOX``) several tests share;
* :mod:`helpers.toy` -- the ``toy`` task kind of the sweep and store tests (registered on import).
"""
