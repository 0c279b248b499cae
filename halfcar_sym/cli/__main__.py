"""``python -m halfcar_sym.cli``: the ``halfcar`` command."""

from halfcar_sym.cli import main

if __name__ == "__main__":  # not when a spawned process imports this module again
    raise SystemExit(main())
