"""``python -m etcsim`` runs the command-line interface."""

from etcsim.cli import main

raise SystemExit(main())
