"""``python -m imitrec``: the command line."""

from .cli import main

raise SystemExit(main())
