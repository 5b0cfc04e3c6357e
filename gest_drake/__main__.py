"""``python -m gest_drake``: the same as the ``gest-drake`` command."""

from gest_drake.cli import main

# The guard matters: worker processes started with "spawn" import this module again.
if __name__ == "__main__":
    raise SystemExit(main())
