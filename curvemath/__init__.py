# SPDX-License-Identifier: GPL-3.0-or-later
"""The curve maths: F-curve evaluation and key planning, numpy only (no bpy)."""
