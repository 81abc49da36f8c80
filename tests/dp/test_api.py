"""The public API of autorot.dp is pinned (design.md rule 1)."""

import autorot.dp as dp


def test_public_api_is_pinned():
    assert sorted(dp.__all__) == sorted(
        ["BellmanBatch", "ControlProblem", "ControlSearch", "IterationRecord", "MemoryUse", "NodeGeometry",
         "PolicyBatch", "Problem", "Result", "Status", "TensorGrid", "Transitions", "apply_policy", "bellman",
         "chain", "greedy_controls", "node_geometry", "policy_for", "solve_policy_iteration",
         "solve_value_iteration", "transitions"]
    )  # fmt: skip
    for name in dp.__all__:
        assert getattr(dp, name) is not None


def test_status_messages_say_what_to_do():
    for status in dp.Status:
        assert status.message and "\n" not in status.message
