"""``python -m envmanip_tamp``: the same as the ``envmanip`` console script."""

from envmanip_tamp.cli import main

raise SystemExit(main())
