"""What a test does when something it needs is missing here (bpy, node, openjd): skipped with the
reason, except in CI (CI=true), where that is a failure."""

import os

import pytest


def skip_or_fail_in_ci(message):
    """Skip the test (or module) that needs what is missing, with the reason; in CI (CI=true) fail."""
    if os.environ.get("CI", "").lower() == "true":
        pytest.fail(f"CI=true: {message}", pytrace=False)
    pytest.skip(message, allow_module_level=True)


def skip_or_fail_without_node(message):
    """As skip_or_fail_in_ci for a test that needs Node, but skipped on a leg that says Node runs on the
    other legs instead (RD_NODE_ELSEWHERE, the reason: the trixie chroot has no Node)."""
    elsewhere = os.environ.get("RD_NODE_ELSEWHERE")
    if elsewhere:
        pytest.skip(f"{message} ({elsewhere})", allow_module_level=True)
    skip_or_fail_in_ci(message)
