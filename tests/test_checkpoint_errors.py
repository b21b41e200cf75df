"""Checkpoints: every refusal's whole message (the file, the learner, the field), every compatibility phrase.

What the user reads is the contract here: each error names the file and
what is wrong, and each structural difference is a phrase naming the field
and both values. The expected strings are written out by hand from the
module's documented wording, so a message that loses its file, its learner
or a value fails (``tools/mutate.py``'s checkpoint group found them unguarded).
"""

from __future__ import annotations

import re
import zipfile
from pathlib import Path

import numpy as np
import pytest

import myolearn
from myolearn.features import TileCoder, Tiling
from myolearn.learn import TDLambda
from myolearn.runtime import CheckpointError, load_checkpoint, read_checkpoint, save_checkpoint
from myolearn.runtime.checkpoint import compatibility, load_compatible, load_learners
from test_checkpoint import make, rewrite


def refused(path, problem: str) -> str:
    """The whole message of a CheckpointError, as a regular expression matching it exactly."""
    return "^" + re.escape(f"checkpoint {path}: {problem}") + "$"


ONE = (Tiling((0, 1, 2), 6, 8),)


def coder(ranges=((0, 1),) * 3, tilings=ONE, **kw):
    """The tests' coder (3 inputs, one tiling, hashed into 2000) with what a case changes."""
    return TileCoder(list(ranges), list(tilings), **{"memory_size": 2000, **kw})


@pytest.mark.parametrize(
    ("got", "phrases"),
    [
        (coder(((0, 1), (0, 1), (0, 0.5))), ["range of input 2: expected [0, 1], got [0, 0.5]"]),
        # an input made integer: its range (now its values' span) and the integer inputs both named
        (
            coder(((0, 1), (0, 1), (0, 2)), integer_inputs={2: 3}),
            ["range of input 2: expected [0, 1], got [0, 2]", "integer inputs: expected {}, got {2: 3}"],
        ),
        (coder(offsets="uniform"), ["tile offsets: expected 'asymmetric', got 'uniform'"]),
        (coder(hash_seed=7), ["hash seed: expected 0, got 7"]),
        (coder(bias=False), ["bias unit: expected True, got False", "feature count: expected 2001, got 2000"]),
    ],
)
def test_each_tile_coder_difference_is_one_phrase_with_both_values(got, phrases):
    assert compatibility(make("ac"), make("ac", tiles=got)) == phrases


def test_what_is_not_structural_is_not_named():
    # the range of an input that is integer on both sides is not compared (its values are)
    a = coder(((0, 1), (0, 1), (0, 2)), integer_inputs={2: 3})
    b = coder(((0, 1), (0, 1), (0, 4)), integer_inputs={2: 3})
    assert compatibility(make("ac", tiles=a), make("ac", tiles=b)) == []
    # a hash seed means nothing without hashing
    plain = TileCoder([(0, 1)] * 3, [Tiling((0, 1, 2), 6, 8)])
    seeded = TileCoder([(0, 1)] * 3, [Tiling((0, 1, 2), 6, 8)], hash_seed=7)
    assert compatibility(make("ac", tiles=plain), make("ac", tiles=seeded)) == []


def test_several_tilings_are_listed_in_order():
    two = [Tiling((0, 1, 2), 6, 8), Tiling((0, 1), 4, 2)]
    other = [Tiling((0, 1, 2), 5, 8), Tiling((0, 1), 4, 2)]
    assert compatibility(make("ac", tiles=coder(tilings=two)), make("ac", tiles=coder(tilings=other))) == [
        "tilings: expected [inputs (0, 1, 2) N=6 x8; inputs (0, 1) N=4 x2], "
        "got [inputs (0, 1, 2) N=5 x8; inputs (0, 1) N=4 x2]"
    ]


def test_restoring_into_a_learner_names_every_differing_parameter(tmp_path):
    p = save_checkpoint(tmp_path / "ac.npz", make("ac"))
    small = coder(memory_size=500)
    with pytest.raises(
        CheckpointError,
        match=refused(
            p,
            "parameters differ from the learner's: ['tiles'] (memory "
            "size: expected 500, got 2000; feature count: expected "
            "501, got 2001)",
        ),
    ):
        load_checkpoint(p, into=make("ac", tiles=small))
    # a parameter the file lacks is a difference too (on either side)
    q = save_checkpoint(tmp_path / "td.npz", make("td"))
    rewrite(q, edit_meta=lambda m: m["learners"]["learner"]["params"].pop("alpha"))
    with pytest.raises(CheckpointError, match=refused(q, "parameters differ from the learner's: ['alpha']")):
        load_checkpoint(q, into=make("td"))


def test_the_learner_is_named_when_the_file_holds_several_or_another_name(tmp_path):
    p = save_checkpoint(tmp_path / "two.npz", {"learner": make("td"), "other": make("td")})
    with pytest.raises(
        CheckpointError, match=refused(p, "learner 'learner': parameters differ from the learner's: ['alpha']")
    ):
        load_learners(p, into={"learner": make("td", alpha=0.5), "other": make("td")})
    q = save_checkpoint(tmp_path / "one.npz", {"critic": make("td")})
    with pytest.raises(
        CheckpointError, match=refused(q, "learner 'critic': parameters differ from the learner's: ['alpha']")
    ):
        load_learners(q, into={"critic": make("td", alpha=0.5)})
    with pytest.raises(
        CheckpointError, match=refused(p, "holds 2 learners (learner, other): load them with load_learners")
    ):
        load_compatible(p, make("td"))


def test_load_compatible_names_malformed_parameters_and_a_state_that_does_not_fit(tmp_path):
    p = save_checkpoint(tmp_path / "ac.npz", make("ac"))
    rewrite(p, edit_meta=lambda m: m["learners"]["learner"]["params"].pop("tiles"))
    with pytest.raises(
        CheckpointError, match=refused(p, "parameters of ActorCritic are malformed (KeyError: 'tiles')")
    ):
        load_compatible(p, make("ac"))
    q = save_checkpoint(tmp_path / "td.npz", make("td"))
    rewrite(q, replace={"learner/steps": np.zeros(3, dtype=np.int64)}, rehash=True)  # whole, hashed, the wrong shape
    with pytest.raises(
        CheckpointError,
        match=refused(q, "state does not fit the learner (state['steps'] has shape (3,), expected (1,))"),
    ):
        load_compatible(q, make("td"))


@pytest.mark.parametrize(
    ("edit", "problem"),
    [
        (lambda m: m.update(learners={}), "metadata is malformed: 'learners' must be a non-empty object"),
        (lambda m: m.update(learners="td"), "metadata is malformed: 'learners' must be a non-empty object"),
        (
            lambda m: m["learners"]["learner"].pop("class"),
            "metadata is malformed: learner 'learner' has no 'class' (str)",
        ),
        (
            lambda m: m["learners"]["learner"]["arrays"]["trace_scale"].pop("dtype"),
            "metadata is malformed: array 'trace_scale' of learner 'learner' needs dtype, shape and sha256",
        ),
        (
            lambda m: m["learners"]["learner"]["arrays"]["trace_scale"].pop("sha256"),
            "metadata is malformed: array 'trace_scale' of learner 'learner' needs dtype, shape and sha256",
        ),
        (
            lambda m: m["learners"]["learner"]["arrays"]["trace_scale"].update(shape=[2.0]),
            "metadata is malformed: array 'trace_scale' of learner 'learner' needs dtype, shape and sha256",
        ),
        (
            lambda m: m["learners"]["learner"]["arrays"].update(trace_scale=["float64"]),
            "metadata is malformed: array 'trace_scale' of learner 'learner' needs dtype, shape and sha256",
        ),
    ],
)
def test_malformed_metadata_is_named(tmp_path, edit, problem):
    p = save_checkpoint(tmp_path / "td.npz", make("td"))
    rewrite(p, edit_meta=edit)
    with pytest.raises(CheckpointError, match=refused(p, problem)) as e:
        read_checkpoint(p)
    assert e.value.path == p and e.value.problem == problem


def test_files_that_cannot_be_read_are_named(tmp_path):
    with pytest.raises(CheckpointError, match=refused(tmp_path, "is not a file")):
        read_checkpoint(tmp_path)
    with pytest.raises(CheckpointError, match=refused(tmp_path / "none.npz", "no such file")) as e:
        read_checkpoint(tmp_path / "none.npz")
    assert e.value.problem == "no such file" and e.value.path == tmp_path / "none.npz"
    (tmp_path / "empty.npz").write_bytes(b"")
    with pytest.raises(
        CheckpointError,
        match=refused(tmp_path / "empty.npz", "not a myolearn checkpoint (an empty file, not an .npz archive)"),
    ):
        read_checkpoint(tmp_path / "empty.npz")
    mem = Path("/proc/self/mem")  # a regular file whose read fails (EIO) even for root
    if mem.is_file():
        with pytest.raises(CheckpointError, match=refused(mem, "cannot be read ([Errno 5] Input/output error)")):
            read_checkpoint(mem)


def test_a_corrupted_archive_names_the_entry_it_was_reading(tmp_path):
    p = save_checkpoint(tmp_path / "td.npz", make("td"))
    raw = bytearray(p.read_bytes())
    with zipfile.ZipFile(p) as z:
        info = z.getinfo("learner/trace_scale.npy")
    at = info.header_offset + 30 + len(info.filename) + len(info.extra) + info.file_size - 1  # the last data byte
    raw[at] ^= 0xFF
    p.write_bytes(bytes(raw))
    with pytest.raises(
        CheckpointError,
        match=refused(
            p,
            "truncated or corrupted archive in entry "
            "'learner/trace_scale' (Bad CRC-32 for file "
            "'learner/trace_scale.npy')",
        ),
    ):
        read_checkpoint(p)
    whole = save_checkpoint(tmp_path / "cut.npz", make("td")).read_bytes()
    (tmp_path / "cut.npz").write_bytes(whole[:-30])  # the central directory's end cut: no entry is ever read
    with pytest.raises(
        CheckpointError,
        match=rf"^checkpoint {re.escape(str(tmp_path / 'cut.npz'))}: truncated or "
        r"corrupted archive \((?!.*in entry)",
    ):
        read_checkpoint(tmp_path / "cut.npz")


class OddKeys(TDLambda):
    """A learner whose state has a key that is no plain name (a path separator), or holds Python objects."""

    key, value = "w/0", None

    def get_state(self):
        state = super().get_state()
        state[self.key] = state["steps"] if self.value is None else self.value
        return state


def test_what_cannot_be_saved_is_named(tmp_path):
    p = tmp_path / "x.npz"
    with pytest.raises(TypeError, match=r"^learners must be a Learner or a mapping name -> Learner, got list$"):
        save_checkpoint(p, [make("td")])
    with pytest.raises(ValueError, match=r"^learners is empty: nothing to save$"):
        save_checkpoint(p, {})
    with pytest.raises(
        ValueError,
        match=re.escape("learner name '.x' must be letters, digits, '_', '.' or '-' (not starting with '.' or '-')")
        + "$",
    ):
        save_checkpoint(p, {".x": make("td")})
    with pytest.raises(TypeError, match=r"^extra must be a mapping, got list$"):
        save_checkpoint(p, make("td"), extra=[1])
    odd = OddKeys(10, alpha=0.1, gamma=0.9, lambda_=0.5)
    with pytest.raises(ValueError, match=r"^learner 'learner': state key 'w/0' is not a plain name$"):
        save_checkpoint(p, odd)
    odd.key, odd.value = "objects", np.array([None, 1], dtype=object)
    with pytest.raises(
        TypeError,
        match=re.escape("learner 'learner': state['objects'] holds Python objects (checkpoints hold no pickle)") + "$",
    ):
        save_checkpoint(p, odd)
    assert not list(tmp_path.iterdir())  # nothing written


def test_wrong_into_arguments_are_named(tmp_path):
    p = save_checkpoint(tmp_path / "td.npz", make("td"))
    with pytest.raises(TypeError, match=r"^into must be a Learner, got str$"):
        load_checkpoint(p, into="td")
    with pytest.raises(
        TypeError,
        match=re.escape("into must be a mapping name -> Learner (for one learner: load_checkpoint), got list") + "$",
    ):
        load_learners(p, into=[make("td")])


def test_the_metadata_records_the_package_version(tmp_path):
    meta, _ = read_checkpoint(save_checkpoint(tmp_path / "td.npz", make("td")))
    assert meta["myolearn"] == myolearn.__version__ and meta["format"] == "myolearn-checkpoint"


def test_a_save_into_a_missing_folder_is_the_os_error_with_a_note(tmp_path):
    target = tmp_path / "no-such-folder" / "td.npz"
    with pytest.raises(FileNotFoundError) as e:
        save_checkpoint(target, make("td"))
    assert e.value.__notes__ == [f"while writing checkpoint {target} (the previous file, if any, is unchanged)"]
    assert not (tmp_path / "no-such-folder").exists()
