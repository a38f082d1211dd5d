"""``python -m apf_mj``: the same as the ``apf-mj`` command."""

import sys

from apf_mj._launch import main

sys.exit(main())
