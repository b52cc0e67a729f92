# SPDX-License-Identifier: GPL-3.0-or-later
"""The command line's exit statuses, in one place (README.md, *Command line*).

0 done (and clean); 1 findings (or skipped targets) with --strict; 2 bad usage, a file that cannot be
read or an output that cannot be written; 3 merge --expect found parts missing; 130 / 143 stopped by
SIGINT / SIGTERM, with nothing written.
"""

import signal

EXIT_OK, EXIT_FINDINGS, EXIT_USAGE = 0, 1, 2
EXIT_PARTS_MISSING = 3
EXIT_SIGNAL = {signal.SIGINT: 130, signal.SIGTERM: 143}  # 128 + the signal number, as shells report it
