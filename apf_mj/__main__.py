"""``python -m apf_mj``: the same as the ``apf-mj`` command."""

import sys

from apf_mj.cli.main import main

sys.exit(main())
