"""``python -m sphmpi``: the same as the ``sphmpi`` command."""
from sphmpi.cli import main

raise SystemExit(main())
