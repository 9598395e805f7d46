"""``python -m fuzzypdc.cli``: the ``fuzzypdc`` command."""

import sys

from fuzzypdc.cli import main

sys.exit(main())
