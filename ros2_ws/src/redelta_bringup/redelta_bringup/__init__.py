# Copyright 2026 The redelta authors
# SPDX-License-Identifier: Apache-2.0
"""redelta_bringup: launch files, parameter files and the demo runner."""
