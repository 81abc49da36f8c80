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
        obj = getattr(dp, name)  # raises if a listed name is missing
        # defined in autorot (not a re-exported third-party object) and documented (design.md rule 7)
        assert obj.__module__.startswith("autorot."), (name, obj.__module__)
        assert obj.__doc__ and obj.__doc__.strip(), name


def test_status_messages_say_what_to_do():
    for status in dp.Status:
        assert status.message and "\n" not in status.message
