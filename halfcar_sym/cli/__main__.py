"""``python -m halfcar_sym.cli``: the ``halfcar`` command."""

from halfcar_sym.cli import main

raise SystemExit(main())
