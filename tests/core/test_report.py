"""The report shape every operation shares (operations/report.py): statuses, messages with codes, the
summary line built one way."""

import copy
import json
import pickle
from dataclasses import dataclass
from types import SimpleNamespace

from rotation_doctor.cli import tables
from rotation_doctor.operations.report import (Code, EditOutcome, EditReport, Message, Status, TargetsReport,
                                               plural, some_names)


@dataclass
class Turned(EditOutcome):
    done_word = "turned"


@dataclass
class TurnReport(TargetsReport, EditReport):
    nothing_done = "Nothing turned"

    def done_summary(self, done):
        return f"Turned {plural(len(done), 'target')}; worst {self.worst.worst_deviation_deg:g}°{self.worst.where()}"

    def nothing_to_do_summary(self, unchanged):
        return f"Nothing to turn on {plural(len(unchanged), 'target')}"


def test_a_message_is_its_sentence_and_carries_its_code_and_target():
    message = Message(Code.DRIVEN, "Arm skipped: its rotation is driven by a driver", "Arm")
    assert message == "Arm skipped: its rotation is driven by a driver" and isinstance(message, str)
    assert (message.code, message.label) == (Code.DRIVEN, "Arm")
    assert json.dumps({"reason": message}) == '{"reason": "Arm skipped: its rotation is driven by a driver"}'
    for kept in (copy.deepcopy(message), pickle.loads(pickle.dumps(message))):
        assert kept == message and (kept.code, kept.label) == (Code.DRIVEN, "Arm")
    about = Message.about(SimpleNamespace(label="Rig / Arm", names=("Rig", "Arm")), Code.DRIVEN, "Rig / Arm: driven")
    assert (about.label, about.names) == ("Rig / Arm", ("Rig", "Arm"))
    assert pickle.loads(pickle.dumps(about)).names == ("Rig", "Arm")  # (from a --jobs worker)


def test_the_command_line_leaves_out_the_drivers_warning_of_the_target_it_names_not_of_its_label_twin():
    # Armature "Rig" with bone "A / B" and armature "Rig / A" with bone "B": one label, two targets.
    twins = [SimpleNamespace(label="Rig / A / B", names=names) for names in (("Rig", "A / B"), ("Rig / A", "B"))]
    warnings = [Message.about(twin, Code.DRIVEN, "Rig / A / B: its rotation is driven by a driver") for twin in twins]
    args = SimpleNamespace()
    tables.warn(args, warnings, twins, python_driven_names={("Rig", "A / B")})  # its own reason in the table
    assert args.file_warnings == ["Rig / A / B: its rotation is driven by a driver"]  # the other's, said


def test_the_command_line_words_of_a_status_are_the_operations_own():
    assert Turned("A").status_word == "turned"
    assert Turned("A", status=Status.UNCHANGED).status_word == "unchanged"
    assert Turned("A", status=Status.SKIPPED).status_word == "skipped"


def test_results_by_status_and_the_worst():
    done = [Turned("A", worst_deviation_deg=0.5, worst_frame=3.0),
            Turned("B", worst_deviation_deg=2.0, worst_frame=7.5)]
    left = Turned("C")
    left.leave_unchanged("nothing to turn")
    refused = Turned("D")
    refused.skip(Message(Code.NOT_EDITABLE, "it is linked"))
    report = TurnReport(results=done + [left, refused])
    assert (report.done, report.unchanged, report.skipped) == (done, [left], [refused])
    assert report.worst is done[1] and report.worst.where() == " at frame 7.5 on B"
    assert Turned("E", worst_frame=4.0).where() == ""  # nothing moved there
    assert report.summary() == "Turned 2 targets; worst 2° at frame 7.5 on B; skipped 1"


def test_a_summary_without_anything_done_says_why():
    left = Turned("A", status=Status.UNCHANGED, reason="nothing to turn")
    refused = [Turned(name, status=Status.SKIPPED, reason="it is linked") for name in "BCDE"]
    assert TurnReport(results=[left] + refused).summary() == "Nothing to turn on 1 target; skipped 4"
    assert TurnReport(results=refused).summary() == "Nothing turned (it is linked: 4 targets)"
    alone = Turned("F", status=Status.SKIPPED, reason="its rotation is driven")
    assert TurnReport(results=[alone] + refused).summary() == (
        "Nothing turned (F: its rotation is driven; it is linked: 4 targets)")
    assert TurnReport().summary() == "Nothing turned"
    assert TurnReport().worst is None


def test_names_and_counts_in_words():
    assert plural(1, "key") == "1 key" and plural(2, "Euler discontinuity", "Euler discontinuities") == \
        "2 Euler discontinuities"
    assert some_names([Turned(name) for name in "ABCDE"]) == "A, B, C and 2 more"
