"""Names renamed since (issue 21): one name per quantity across the replications' and the live configurations.

The human reward's trace decay is ``reward_trace_decay`` everywhere (the 2011 replication, its study's heat
map axes, a live session's human reward); the traces' form ``{"gamma_lambda", "lambda"}`` is ``trace_form``
(the learners and the 2013 replication). An old name is refused, naming the new one: a configuration key or
value (:attr:`ConfigModel.RENAMED`, :attr:`ConfigModel.RENAMED_VALUES`), a sweep spec's parameter, a learner's
keyword argument (TypeError). A checkpoint written before the rename (``trace_decay`` in its learners'
parameters) still loads, under the new name, and continues exactly.
"""

from __future__ import annotations

import io
import json
import zipfile

import numpy as np
import pytest

from myolearn.config import ConfigError, ConfigModel, load_config
from myolearn.features import TileCoder, Tiling
from myolearn.learn import GVF, ActorCritic, Horde, TDLambda
from myolearn.live.assembly import LiveConfig
from myolearn.papers.pilarski2011.replication import Pilarski2011Config
from myolearn.papers.pilarski2013.replication import Pilarski2013Config
from myolearn.runtime import load_checkpoint, read_checkpoint, save_checkpoint
from myolearn.sweep.spec import SpecError, plan

HUMAN = {"preset": "pilarski2011/human"}

#: (model, configuration, the message, the configuration under the new names)
OLD_KEYS = [
    (
        Pilarski2011Config,
        {"trace_decay": 0.5},
        "config key 'trace_decay' was renamed 'reward_trace_decay'",
        {"reward_trace_decay": 0.5},
    ),
    (
        Pilarski2011Config,
        {"long_trace_decay": 0.9},
        "config key 'long_trace_decay' was renamed 'long_reward_trace_decay'",
        {"long_reward_trace_decay": 0.9},
    ),
    (
        Pilarski2011Config,
        {"study": {"heat_x": "trace_decay", "heat_y": "lambda_", "heat_y_values": [0.3]}},
        "config key 'study.heat_x': 'trace_decay' is now 'reward_trace_decay'",
        {"study": {"heat_x": "reward_trace_decay", "heat_y": "lambda_", "heat_y_values": [0.3]}},
    ),
    (
        Pilarski2011Config,
        {"study": {"heat_x": "lambda_", "heat_x_values": [0.3], "heat_y": "trace_decay", "heat_y_values": [0.5]}},
        "config key 'study.heat_y': 'trace_decay' is now 'reward_trace_decay'",
        {
            "study": {
                "heat_x": "lambda_",
                "heat_x_values": [0.3],
                "heat_y": "reward_trace_decay",
                "heat_y_values": [0.5],
            }
        },
    ),
    (
        Pilarski2013Config,
        {"trace_decay": "lambda"},
        "config key 'trace_decay' was renamed 'trace_form'",
        {"trace_form": "lambda"},
    ),
    (
        LiveConfig,
        {**HUMAN, "reward": {"kind": "human", "decay": 0.5}},
        "config key 'reward.decay' was renamed 'reward_trace_decay'",
        {**HUMAN, "reward": {"kind": "human", "reward_trace_decay": 0.5}},
    ),
    (  # no kind given: the branches that could take the key are checked
        LiveConfig,
        {**HUMAN, "reward": {"decay": 0.5}},
        "config key 'reward.decay' was renamed 'reward_trace_decay'",
        {**HUMAN, "reward": {"kind": "human", "reward_trace_decay": 0.5}},
    ),
]


@pytest.mark.parametrize("model,old,message,new", OLD_KEYS, ids=[r[2] for r in OLD_KEYS])
def test_an_old_key_or_value_is_refused_naming_the_new_one(model, old, message, new, tmp_path):
    with pytest.raises(ConfigError) as e:
        load_config(model, old)
    assert str(e.value) == message
    path = tmp_path / "config.json"  # from a file: the file named first
    path.write_text(json.dumps(old, indent=2))
    with pytest.raises(ConfigError) as e:
        load_config(model, path)
    assert str(e.value) == f"{path}: {message}"
    cfg = load_config(model, new)  # the new name takes the same value
    assert load_config(model, cfg.to_json()) == cfg


def test_an_old_key_set_on_the_command_line_is_refused():
    with pytest.raises(ConfigError, match=r"^config key 'trace_decay' was renamed 'trace_form'$"):
        Pilarski2013Config.load({}, overrides={"trace_decay": "lambda"})
    with pytest.raises(ConfigError, match=r"^config key 'trace_decay' was renamed 'reward_trace_decay'$"):
        Pilarski2011Config.quick(trace_decay=0.5)
    assert Pilarski2011Config.quick(reward_trace_decay=0.5).reward_trace_decay == 0.5


def test_every_renamed_key_is_no_field_and_its_new_name_is_one():
    """A model's RENAMED maps an old key (no field of the model any more) to a field it has; RENAMED_VALUES
    names fields, and each new value is one the field accepts."""
    models, todo = [], list(ConfigModel.__subclasses__())
    while todo:
        m = todo.pop()
        models.append(m)
        todo += m.__subclasses__()
    renaming = [m for m in models if m.RENAMED or m.RENAMED_VALUES]
    assert {m.__name__ for m in renaming} >= {"Pilarski2011Config", "Pilarski2013Config", "HumanRewardConfig"}
    for m in renaming:
        for old, new in m.RENAMED.items():
            assert old not in m.model_fields and new in m.model_fields, (m.__name__, old, new)
        for key, values in m.RENAMED_VALUES.items():
            assert key in m.model_fields, (m.__name__, key)
            for old, new in values.items():
                assert str(m.model_fields[key].annotation).count(repr(new)) == 1, (m.__name__, key, new)
                assert repr(old) not in str(m.model_fields[key].annotation), (m.__name__, key, old)


@pytest.mark.parametrize(
    "spec,message",
    [
        (
            {"experiment": "pilarski2011", "grid": {"trace_decay": [0.01, 0.9]}},
            "the sweep spec: key 'grid.trace_decay': parameter 'trace_decay' was renamed 'reward_trace_decay'",
        ),
        (
            {"experiment": "pilarski2013", "config": {"trace_decay": "lambda"}},
            "the sweep spec: key 'config.trace_decay': parameter 'trace_decay' was renamed 'trace_form'",
        ),
        (
            {"experiment": "pilarski2013", "random": {"draws": 1, "params": {"trace_decay": {"choice": ["lambda"]}}}},
            "the sweep spec: key 'random.params.trace_decay': parameter 'trace_decay' was renamed 'trace_form'",
        ),
    ],
)
def test_a_sweep_spec_with_an_old_parameter_is_refused_naming_the_new_one(spec, message):
    with pytest.raises(SpecError) as e:
        plan(spec)
    assert str(e.value) == message


def test_a_sweep_spec_with_an_old_value_is_refused_naming_the_new_one(tmp_path):
    path = tmp_path / "spec.yaml"
    path.write_text("experiment: pilarski2011\ngrid:\n  study.heat_x: [trace_decay]\n")
    with pytest.raises(SpecError) as e:
        plan(path)
    assert str(e.value).startswith(f"{path}: key 'grid.study.heat_x': ")
    assert str(e.value).endswith(": 'trace_decay' is now 'reward_trace_decay'")
    path.write_text("experiment: pilarski2011\ngrid:\n  study.heat_x: [reward_trace_decay]\n")
    assert [r.config["study"]["heat_x"] for r in plan(path).runs] == ["reward_trace_decay"]


# ---------------------------------------------------------------------------- learners
TC = TileCoder([(0.0, 1.0)] * 2, [Tiling((0, 1), 4, 3)])


def _ac(**kw):
    return ActorCritic(TC, 1, alpha_v=0.1, alpha_mu=0.01, gamma=0.9, lambda_v=0.6, lambda_w=0.6, seed=3, **kw)


def _horde(**kw):
    return Horde(TC.n_features, [GVF("a", 0.9, 0.6, 0.1, "replacing")], **kw)


def _td(**kw):
    return TDLambda(TC.n_features, alpha=0.1, gamma=0.9, lambda_=0.6, **kw)


MAKERS = {"ActorCritic": _ac, "Horde": _horde, "TDLambda": _td}


@pytest.mark.parametrize("name", MAKERS)
def test_the_old_keyword_argument_is_a_type_error_naming_the_new_one(name):
    with pytest.raises(TypeError, match=rf"^{name}\(\) argument 'trace_decay' was renamed 'trace_form'$"):
        MAKERS[name](trace_decay="lambda")
    assert MAKERS[name](trace_form="lambda").params()["trace_form"] == "lambda"


def _drive(learner, T, start=0):
    """Steps ``start..T-1`` of a fixed random stream; what the learner gave back at each (its bytes)."""
    rng = np.random.default_rng(0)
    out = []
    for t in range(T):
        o, r, o2 = rng.random(2), float(rng.normal()), rng.random(2)
        if t < start:
            continue
        if isinstance(learner, ActorCritic):
            out.append(learner.step(r, o).copy())
        elif isinstance(learner, Horde):
            out.append(learner.update(TC.indices(o), np.array([r]), TC.indices(o2)).copy())
        else:
            out.append(np.array([learner.update(TC.indices(o), r, TC.indices(o2))]))
    return np.concatenate(out).tobytes()


def _as_written_before(path):
    """Rewrite a checkpoint's metadata as the code before the rename wrote it: ``trace_decay`` for
    ``trace_form`` in its learner's parameters (the arrays, and their hashes, untouched)."""
    with zipfile.ZipFile(path) as z:
        entries = {n: z.read(n) for n in z.namelist()}
    meta = json.loads(np.load(io.BytesIO(entries["__meta__.npy"])).tobytes())
    params = meta["learners"]["learner"]["params"]
    params["trace_decay"] = params.pop("trace_form")
    buf = io.BytesIO()
    np.save(buf, np.frombuffer(json.dumps(meta, sort_keys=True).encode(), dtype=np.uint8))
    entries["__meta__.npy"] = buf.getvalue()
    with zipfile.ZipFile(path, "w") as z:
        for n, b in entries.items():
            z.writestr(n, b)


@pytest.mark.parametrize("name", MAKERS)
def test_a_checkpoint_written_before_the_rename_loads_and_continues_exactly(name, tmp_path):
    straight, first = MAKERS[name](trace_form="lambda"), MAKERS[name](trace_form="lambda")
    whole = _drive(straight, 120)
    head = _drive(first, 60)
    path = save_checkpoint(tmp_path / "old.npz", first)
    _as_written_before(path)
    with zipfile.ZipFile(path) as z:
        raw = json.loads(np.load(io.BytesIO(z.read("__meta__.npy"))).tobytes())
    assert raw["learners"]["learner"]["params"]["trace_decay"] == "lambda"  # the old key, as written before
    assert "trace_form" not in raw["learners"]["learner"]["params"]
    meta, _ = read_checkpoint(path)
    assert meta["learners"]["learner"]["params"]["trace_form"] == "lambda"  # read under the new name
    resumed = load_checkpoint(path)
    assert resumed.params()["trace_form"] == "lambda"  # not the default
    assert head + _drive(resumed, 120, 60) == whole  # bit for bit as the learner that never stopped
    into = MAKERS[name](trace_form="lambda")
    assert load_checkpoint(path, into=into) is into  # the saved parameters equal a new learner's
