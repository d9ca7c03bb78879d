# SPDX-License-Identifier: BSD-3-Clause
"""``python -m catmanip``: the command line."""

from catmanip.cli import main

raise SystemExit(main())
