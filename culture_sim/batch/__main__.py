"""``python -m culture_sim.batch``: the batch runner's own command line (see ``runner.main``)."""

from .runner import main

raise SystemExit(main())
