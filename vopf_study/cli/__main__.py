"""``python -m vopf_study.cli``: the ``vopf`` command."""

from vopf_study.cli.main import main

raise SystemExit(main())
