"""``python -m raltper_eval``: the ``raltper`` command."""

from raltper_eval.cli import main

raise SystemExit(main())
