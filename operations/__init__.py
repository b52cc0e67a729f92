# SPDX-License-Identifier: GPL-3.0-or-later
"""The operations: analysis, conversion, fixes, re-bake, simplify, visual bake, clean-up."""
