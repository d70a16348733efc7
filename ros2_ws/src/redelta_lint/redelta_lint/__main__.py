# Copyright 2026 The redelta authors
# SPDX-License-Identifier: Apache-2.0
"""``python -m redelta_lint PACKAGE_DIR...``: every check on every package folder."""

import sys

from redelta_lint import main

sys.exit(main())
