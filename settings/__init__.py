# SPDX-License-Identifier: GPL-3.0-or-later
"""Enum items, settings and UI state: below the operators and the panels."""
