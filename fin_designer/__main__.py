"""`python -m fin_designer` runs the command-line interface."""

from fin_designer.cli import main

raise SystemExit(main())
