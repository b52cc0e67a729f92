# SPDX-License-Identifier: GPL-3.0-or-later
"""What the command line prints: tables of report entries on stdout, warnings in short on stderr."""

import sys

from ..operations.report import Code


def print_table(rows, header, stream=None):
    if not rows:
        return
    stream = stream or sys.stdout
    widths = [max(len(str(cell)) for cell in column) for column in zip(header, *rows)]
    pattern = "  ".join(f"{{:<{width}}}" for width in widths)
    print("  " + pattern.format(*header).rstrip(), file=stream)
    for row in rows:
        print("  " + pattern.format(*(str(cell) for cell in row)).rstrip(), file=stream)


def name_cells(entries):
    """The header cells and a function giving each entry's cells that say which rotation it is.

    An action column is there when some target appears with more than one action; each name once.
    """
    actions = {}
    for entry in entries:
        actions.setdefault((entry["object"], entry["bone"]), set()).add(entry.get("action"))
    with_action = any(len(names) > 1 for names in actions.values())

    def cells(entry):
        name = entry["object"] + (f" / {entry['bone']}" if entry["bone"] else "")
        return (name, entry.get("action") or "") if with_action else (name,)
    return (("target", "action") if with_action else ("target",)), cells


def blank_if_skipped(entry, value):
    return "" if entry["status"] == "skipped" or value is None else value


def note(entry):
    """The table's note: why a target was skipped or left unchanged, or whose curves it plays."""
    if entry["reason"] or not entry.get("shares_with"):
        return entry["reason"]
    return f"plays the same curves as {entry['shares_with']}"


def keys_table(entries, before=True):
    """The table of an edit that counts keys (simplify, bake, clean up)."""
    header, names = name_cells(entries)
    rows = [(*names(e), e["rotation_mode"], e["status"])
            + ((e["keys_before"],) if before else ()) + (e["keys"], f"{e['worst_deviation_deg']:.3g}", note(e))
            for e in entries]
    print_table(rows, (*header, "mode", "status") + (("keys before",) if before else ())
                + ("keys", "worst deg", "note"))


def warnings_in_short(warnings, labels):
    """One line per distinct warning (``report.Message``'s): the same text for many of the `labels`
    targets once, with a count."""
    by_text = {}
    for warning in warnings:
        label = warning.label if warning.label in labels else None
        text = warning if label is None else warning[len(label):].lstrip(":").strip()
        by_text.setdefault(text, []).append(label)
    return [_said_once(text, owners) for text, owners in by_text.items()]


def _said_once(text, owners):
    named = [name for name in owners if name is not None]
    if len(owners) == 1 or not named:
        return text if not named else f"{named[0]}: {text}"
    shown = ", ".join(named[:3]) + (f" and {len(named) - 3} more" if len(named) > 3 else "")
    return f"{len(owners)} targets ({shown}): {text}"


def warn(args, warnings, targets, python_driven_names=()):
    """Print the `warnings` about `targets` in short, and keep them for the file's report entry."""
    # A target whose Python driver is off has its own reason in the table: no second word on drivers.
    # (Matched by names: two targets can have one label.)
    warnings = [w for w in warnings if not (w.code is Code.DRIVEN and w.names in python_driven_names)]
    lines = warnings_in_short(warnings, {target.label for target in targets})
    for line in lines:
        print(f"warning: {line}", file=sys.stderr)
    args.file_warnings = getattr(args, "file_warnings", []) + lines


def said(args, result, step=None, summary=None):
    """Print a library report's summary line (of one `step`; `summary` if given) and its warnings."""
    print(f"{args.file}: {step + ': ' if step else ''}{summary or result.summary()}")
    for warning in result.warnings:
        print(f"warning: {warning}", file=sys.stderr)
