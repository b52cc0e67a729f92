# SPDX-License-Identifier: GPL-3.0-or-later
"""`rotation_doctor fix FILE [--flips] [--euler] -o OUT.blend`: quaternion sign flips and Euler
discontinuities (both when neither is asked for), in each take's pass."""

from ..operations.report import plural, takes_left_alone_in_short
from . import arguments
from .edits import edited_file_report, fidelity_entries, pass_label, take_passes, takes_left_alone
from .loading import load
from .safe_points import progress
from .staging import output_path
from .tables import blank_if_skipped, name_cells, note, print_table, warn
from .targets import identities, python_driven, select_targets

_SHOWN_IN_FULL = 12  # a longer table shows what was fixed or refused; the unchanged are counted


def add_arguments(sub):
    arguments.edited_file(sub)
    sub.add_argument("--flips", action="store_true", help="make quaternion keys continuous")
    sub.add_argument("--euler", action="store_true", help="order-aware Euler filter")
    arguments.all_actions(sub, "also fix every other take of each target (its NLA strips' actions, unused actions "
                               "made for it); default: the active actions")
    arguments.edit_options(sub)


class _Fixes:
    """What the passes of a fix collect: entries, summary lines, warnings, whether anything changed."""

    def __init__(self, targets):
        self.identities = identities(targets)
        self.modes = {target.names: target.rotation_mode for target in targets}
        self.scripted = python_driven(targets)
        self.entries, self.lines, self.warnings, self.changed = [], [], [], False


def run(args):
    out = output_path(args)
    load(args.file, args.bvh_rotate_mode, args.quiet, args.verbose)
    targets = select_targets(args.objects, args.bones)
    fixes = _Fixes(targets)
    for action_name, pass_targets in take_passes(targets, args.all_actions):
        _fix_pass(args, pass_targets, action_name, fixes)
    left_alone = takes_left_alone(targets, args.all_actions)
    for line in _summary_lines(fixes, targets, left_alone):
        print(f"{args.file}: {line}")
    _print_fixes(fixes.entries)
    warn(args, fixes.warnings, targets, fixes.scripted)
    return edited_file_report(args, out, fixes.entries, fixes.changed, left_alone,
                              problems_fixed=sum(e["problems_fixed"] for e in fixes.entries))


def _wanted_fixes(args):
    """(name, library function) of each fix asked for: both when neither flag is given."""
    from ..operations import fixes

    both = not (args.flips or args.euler)
    return [(wanted, function) for wanted, function in (("flips", fixes.fix_quaternion_flips),
                                                        ("euler", fixes.euler_filter))
            if both or getattr(args, wanted)], both


def _fix_pass(args, targets, action_name, fixes):
    """Run each fix asked for over one take's `targets`, collecting into `fixes`."""
    wanted_fixes, both = _wanted_fixes(args)
    for wanted, function in wanted_fixes:
        result = function(targets, progress=progress(args, label=pass_label(action_name, args, wanted)))
        if not both or result.fixed or result.unchanged:  # by default, a fix speaks if it had something to do
            fixes.lines.append(result.summary() + (f" (in {action_name})" if action_name else ""))
        fixes.changed |= bool(result.fixed)
        fixes.warnings.extend(result.warnings)
        fixes.entries.extend(_fix_entries(result, wanted, fixes, action_name))


def _fix_entries(result, wanted, fixes, action_name):
    """The report entries of one fix's results (a fix leaves out the targets of modes it is not for)."""
    entries = fidelity_entries(result.results, fixes.identities, fixes.scripted, action_name)
    for entry, item in zip(entries, result.results):
        entry.update({"fix": wanted, "rotation_mode": fixes.modes.get(item.names, entry.get("rotation_mode")),
                      "worst_at_keys_deg": item.worst_pose_change_deg, "problems_fixed": item.problems_fixed,
                      "keys_changed": item.keys_changed, "keys_added": item.keys_added})
    return entries


def _summary_lines(fixes, targets, left_alone):
    lines = list(fixes.lines)
    if not lines:
        skipped = sum(e["status"] == "skipped" for e in fixes.entries)
        lines.append(f"Nothing to fix; skipped {plural(skipped, 'target')}" if skipped
                     else "Not applicable: no quaternion or Euler targets" if targets
                     else "Nothing to fix: no rotation animation")
    if left_alone:
        lines.append(takes_left_alone_in_short(left_alone))
    return lines


def _print_fixes(entries):
    header, names = name_cells(entries)
    shown = [e for e in entries if len(entries) <= _SHOWN_IN_FULL or e["status"] != "unchanged"]
    print_table([(*names(e), e["rotation_mode"], e["fix"], e["status"], blank_if_skipped(e, e["problems_fixed"]),
                  blank_if_skipped(e, e["keys_changed"]),
                  blank_if_skipped(e, f"{e['worst_deviation_deg']:.2g}"), note(e)) for e in shown],
                (*header, "mode", "fix", "status", "fixed", "keys changed", "worst deg", "note"))
    if shown and len(shown) < len(entries):
        print(f"  and {plural(len(entries) - len(shown), 'unchanged target')}")
