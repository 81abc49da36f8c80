"""Value-function files: round trip, wrong problem, corrupt and truncated files, checkpoint and resume."""

import numpy as np
import pytest

from autorot.dp import Problem
from autorot.io import SolveSpec, ValueFileError, load_value, save_value, solve_to_file

TINY = SolveSpec(levels=(4, 5), r_max=3, iterations_per_level=3)


@pytest.fixture(scope="module")
def solved(tmp_path_factory):
    path = tmp_path_factory.mktemp("v") / "value.npz"
    return path, solve_to_file(Problem(), path, TINY)


def test_round_trip_and_contents(solved):
    path, vf = solved
    back = load_value(path, Problem())
    assert back.complete and back.spec == TINY and back.problem_digest == Problem().digest
    assert len(back.history) == 6 and [h.level for h in back.history] == [0, 0, 0, 1, 1, 1]
    assert back.value.grid.shape == (5,) * 6
    assert all(np.array_equal(a, b) for a, b in zip(back.value.cores, vf.value.cores, strict=True))
    assert not path.with_name(path.name + ".partial.npz").exists()


def test_file_of_another_problem_is_rejected(solved):
    path, _ = solved
    with pytest.raises(ValueFileError, match="another problem"):
        load_value(path, Problem(discount=0.05))


def test_corrupt_and_truncated_files_are_clear_errors(solved, tmp_path):
    path, _ = solved
    data = path.read_bytes()
    (tmp_path / "trunc.npz").write_bytes(data[: len(data) // 2])
    (tmp_path / "junk.npz").write_bytes(b"not a zip file at all")
    for name in ("trunc.npz", "junk.npz"):
        with pytest.raises(ValueFileError, match="corrupt or truncated") as info:
            load_value(tmp_path / name)
        assert "\n" not in str(info.value) and name in str(info.value)
    with pytest.raises(FileNotFoundError):
        load_value(tmp_path / "missing.npz")


def test_interrupted_solve_resumes_from_its_checkpoint(tmp_path):
    path = tmp_path / "v.npz"
    calls = []

    def interrupt_after_four(rec):
        calls.append(rec.iteration)
        if len(calls) == 4:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        solve_to_file(Problem(), path, TINY, progress=interrupt_after_four)
    partial = path.with_name(path.name + ".partial.npz")
    ck = load_value(partial, Problem())
    assert not path.exists() and not ck.complete and len(ck.history) == 4 and ck.level == 1
    resumed = []
    vf = solve_to_file(Problem(), path, TINY, progress=lambda rec: resumed.append(rec.iteration))
    assert resumed == [5, 6]  # only the iterations the interruption had not finished
    assert vf.complete and len(vf.history) == 6 and not partial.exists()


def test_save_is_atomic_no_temporary_left(solved, tmp_path):
    _, vf = solved
    save_value(tmp_path / "a.npz", vf)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.npz"]


def test_spec_validation():
    with pytest.raises(ValueError, match="levels"):
        SolveSpec(levels=(40, 20))
    with pytest.raises(ValueError, match="max rank"):
        SolveSpec(r_max=0)
