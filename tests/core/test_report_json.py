"""The command line's JSON report is strict JSON: a number JSON cannot hold is written as null, named."""

import json
import math

from rotation_doctor.cli.reports import NOT_A_NUMBER_REASON, report_text


def strict_loads(text):
    def refuse(constant):
        raise ValueError(f"{constant} in the report")
    return json.loads(text, parse_constant=refuse)


def test_a_report_of_finite_numbers_is_written_as_it_is():
    report = {"schema": 1, "files": [{"path": "a.blend", "targets": [{"worst_deviation_deg": 0.25, "bone": None}]}]}
    assert report_text(report) == json.dumps(report, indent=2) + "\n"


def test_nan_and_infinities_become_null_and_each_is_named_with_its_place_and_the_reason():
    report = {"files": [{"targets": [{"worst_deviation_deg": math.nan, "frame_range": [1.0, math.inf]}]}],
              "summary": {"worst_deviation_deg": -math.inf}}
    written = strict_loads(report_text(report))
    assert written["files"][0]["targets"][0] == {"worst_deviation_deg": None, "frame_range": [1.0, None]}
    assert written["summary"] == {"worst_deviation_deg": None}
    assert written["nulls"] == [
        {"where": "files[0].targets[0].worst_deviation_deg", "was": "nan", "reason": NOT_A_NUMBER_REASON},
        {"where": "files[0].targets[0].frame_range[1]", "was": "inf", "reason": NOT_A_NUMBER_REASON},
        {"where": "summary.worst_deviation_deg", "was": "-inf", "reason": NOT_A_NUMBER_REASON}]
    assert math.isnan(report["files"][0]["targets"][0]["worst_deviation_deg"])  # the report itself is unchanged
