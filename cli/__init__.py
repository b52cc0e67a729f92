# SPDX-License-Identifier: GPL-3.0-or-later
"""The command line: ``python -m rotation_doctor`` and ``blender -c rotation_doctor``."""
