"""Function-train files: round trip, atomic writes, and clear errors for bad files."""

import numpy as np
import pytest

from autorot.ft import FTFileError, FunctionTrain, Grid


@pytest.fixture
def train(rng) -> FunctionTrain:
    g = Grid(nodes=([0.0, 0.5, 2.0], [1.0, 2.0, 3.0, 5.0], [0.0, 1.0]))
    cores = (rng.standard_normal((1, 3, 2)), rng.standard_normal((2, 4, 3)), rng.standard_normal((3, 2, 1)))
    return FunctionTrain(grid=g, cores=cores)


def test_round_trip_is_bit_exact(train, tmp_path):
    path = train.save(tmp_path / "v.npz")
    back = FunctionTrain.load(path)
    assert back.grid == train.grid
    for a, b in zip(back.cores, train.cores, strict=True):
        np.testing.assert_array_equal(a, b)
    # only the target remains: the temporary file was renamed, not left behind
    assert [p.name for p in tmp_path.iterdir()] == ["v.npz"]


def test_overwrite_replaces_the_file(train, tmp_path):
    path = tmp_path / "v.npz"
    train.save(path)
    (2 * train).save(path)
    np.testing.assert_array_equal(FunctionTrain.load(path).to_full(), 2 * train.to_full())


def test_arrays_round_trip_and_extra_keys_are_ignored(train):
    arrays = train.to_arrays()
    arrays["problem_sha256"] = np.array("abc")
    back = FunctionTrain.from_arrays(arrays)
    np.testing.assert_array_equal(back.to_full(), train.to_full())


@pytest.mark.parametrize(
    ("edit", "match"),
    [
        (lambda a: a.update(ft_format=np.array("autorot-ft/99")), "format"),
        (lambda a: a.pop("ft_core_1"), "ft_core_1"),
        (lambda a: a.update(ft_grid_sha256=np.array("0" * 64)), "digest"),
        (lambda a: a.update(ft_core_1=np.zeros((3, 4, 3))), "core 1 has shape"),
    ],
)
def test_bad_array_sets_raise_ft_file_error(train, tmp_path, edit, match):
    arrays = train.to_arrays()
    edit(arrays)
    with pytest.raises(FTFileError, match=match):
        FunctionTrain.from_arrays(arrays)
    path = tmp_path / "bad.npz"
    np.savez(path, **arrays)
    with pytest.raises(FTFileError, match="bad.npz"):
        FunctionTrain.load(path)


def test_truncated_file(train, tmp_path):
    path = train.save(tmp_path / "v.npz")
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    with pytest.raises(FTFileError, match="v.npz") as err:
        FunctionTrain.load(path)
    assert isinstance(err.value, ValueError)


def test_corrupted_bytes(train, tmp_path):
    path = train.save(tmp_path / "v.npz")
    data = bytearray(path.read_bytes())
    i = data.find(b"ft_core_0.npy")  # damage the first stored array's payload (CRC mismatch)
    data[i + 200 : i + 260] = b"\xff" * 60
    path.write_bytes(bytes(data))
    with pytest.raises(FTFileError, match="v.npz"):
        FunctionTrain.load(path)


def test_not_an_npz(tmp_path):
    garbage = tmp_path / "g.npz"
    garbage.write_bytes(b"this is not a zip archive at all")
    with pytest.raises(FTFileError, match="g.npz"):
        FunctionTrain.load(garbage)
    single = tmp_path / "a.npy"
    np.save(single, np.zeros(3))
    with pytest.raises(FTFileError, match="single .npy"):
        FunctionTrain.load(single)


def test_pickled_content_is_refused(tmp_path):
    path = tmp_path / "p.npz"
    np.savez(path, ft_format=np.array([{"a": 1}], dtype=object))
    with pytest.raises(FTFileError, match="p.npz"):
        FunctionTrain.load(path)


def test_missing_file(tmp_path):
    with pytest.raises(FileNotFoundError):
        FunctionTrain.load(tmp_path / "nope.npz")
