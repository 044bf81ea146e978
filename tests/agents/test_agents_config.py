"""Hyperparameter files and command-line overrides of agents/ (YAML is data, never evaluated)."""

import re

import pytest
import torch.nn as nn
import yaml

from agents.config import deep_merge, load_hyperparams, parse_overrides, parse_value, policy_kwargs_from_config
from agents.training import resolve_config


def test_parse_value_types():
    assert parse_value("64") == 64
    assert parse_value("1e-3") == pytest.approx(1e-3)  # YAML 1.1 would leave this a string
    assert parse_value("[1.1, 8]") == [1.1, 8]
    assert parse_value("{net_arch: [8, 8]}") == {"net_arch": [8, 8]}
    assert parse_value("tanh") == "tanh"


def test_parse_value_never_evaluates(tmp_path):
    marker = tmp_path / "pwned"
    text = f"__import__('pathlib').Path({str(marker)!r}).touch()"
    assert parse_value(text) == text  # a plain string, not executed
    assert not marker.exists()
    with pytest.raises(ValueError, match=r"--hyperparams x: not YAML: .*tag.*no tags"):  # safe_load refuses them
        parse_value(f"!!python/object/apply:os.system ['touch {marker}']", "--hyperparams x")
    assert not marker.exists()


@pytest.mark.parametrize("text, where", [("[32,", "column 5"), ("{net_arch: [1,", "column 15"),
                                         ("\t[", "column 1")])
def test_parse_value_a_yaml_error_names_the_option_and_column(text, where):
    with pytest.raises(ValueError, match=rf"^--env-kwargs 'c2_range:{re.escape(text)}': not YAML: {where}: ") as e:
        parse_value(text, f"--env-kwargs 'c2_range:{text}'")
    assert not isinstance(e.value, yaml.YAMLError)  # the CLI's ValueError, not PyYAML's
    assert "\n" not in str(e.value)  # one line


def test_parse_overrides_nested_and_errors():
    out = parse_overrides(["learning_rate:3e-4", "policy_kwargs.net_arch:[32,32]", "c2_range:[1.1,8.0]"])
    assert out == {"learning_rate": pytest.approx(3e-4), "policy_kwargs": {"net_arch": [32, 32]},
                   "c2_range": [1.1, 8.0]}
    with pytest.raises(ValueError, match="key:value"):
        parse_overrides(["no_colon"])
    with pytest.raises(ValueError, match="key:value"):
        parse_overrides([":1"])
    with pytest.raises(ValueError, match="key:value"):
        parse_overrides(["a..b:1"])
    with pytest.raises(ValueError, match=r"--hyperparams: 'n_steps.x:2' sets a key below 'n_steps', which an "
                                         r"earlier item set to 1"):
        parse_overrides(["n_steps:1", "n_steps.x:2"], "--hyperparams")
    with pytest.raises(ValueError, match=r"^--hyperparams 'policy_kwargs.net_arch:\[32,': not YAML"):
        parse_overrides(["policy_kwargs.net_arch:[32,"], "--hyperparams")


def test_policy_kwargs_must_be_a_mapping():
    with pytest.raises(ValueError, match=r"policy_kwargs must be a mapping .* got \[1\]"):
        resolve_config(preset="tiny", hyperparams={"policy_kwargs": [1]})


def test_deep_merge_does_not_mutate():
    base = {"a": {"b": 1, "c": 2}, "l": [1, 2]}
    out = deep_merge(base, {"a": {"b": 5}, "l": [3]})
    assert out == {"a": {"b": 5, "c": 2}, "l": [3]}
    assert base == {"a": {"b": 1, "c": 2}, "l": [1, 2]}


def test_merge_order_file_preset_env_overrides(tmp_path):
    f = tmp_path / "h.yml"
    f.write_text(yaml.safe_dump({
        "default": {"n_steps": 1, "gamma": 0.9, "presets": {"p": {"n_steps": 2, "n_epochs": 3}}},
        "Env-v0": {"gamma": 0.5, "presets": {"p": {"n_epochs": 4}}}}))
    assert load_hyperparams("Env-v0", "p", path=f) == {"n_steps": 2, "gamma": 0.5, "n_epochs": 4}
    assert load_hyperparams("Other-v0", "p", path=f) == {"n_steps": 2, "gamma": 0.9, "n_epochs": 3}
    assert load_hyperparams("Env-v0", None, {"gamma": 0.1}, path=f) == {"n_steps": 1, "gamma": 0.1}
    with pytest.raises(ValueError, match="preset"):
        load_hyperparams("Env-v0", "nope", path=f)


def test_shipped_file_presets_and_robust_action_box():
    for preset in ("tiny", "quick", "full"):
        cfg = resolve_config("Chattering-v0", preset=preset)
        assert cfg["env_kwargs"]["c2_range"][0] >= 1.0  # k2 >= Delta: robust designs only
        assert cfg["env_kwargs"]["m_range"][0] >= 1.0  # M >= delta
        assert len(cfg["eval_conditions"]) >= 4
    assert resolve_config(preset="full")["timesteps"] > resolve_config(preset="quick")["timesteps"]


def test_resolve_config_rejects_unknown_keys_and_bad_counts():
    with pytest.raises(ValueError, match="unknown keys"):
        resolve_config(preset="tiny", hyperparams={"learnin_rate": 1e-3})
    with pytest.raises(ValueError, match="timesteps"):
        resolve_config(preset="tiny", timesteps=0)


def test_policy_kwargs_activation_by_name():
    kw = policy_kwargs_from_config({"net_arch": [8], "activation_fn": "ReLU"})
    assert kw == {"net_arch": [8], "activation_fn": nn.ReLU}
    with pytest.raises(ValueError, match="activation_fn"):
        policy_kwargs_from_config({"activation_fn": "os.system"})


def test_linear_learning_rate_is_data_and_decays_to_zero():
    import pickle

    from agents.config import LinearSchedule, ppo_kwargs_from_config

    cfg = resolve_config("ChatteringResidual-v0", preset="tiny", hyperparams={"learning_rate": "lin_1e-3"})
    lr = ppo_kwargs_from_config(cfg)["learning_rate"]
    assert isinstance(lr, LinearSchedule) and lr(1.0) == pytest.approx(1e-3) and lr(0.25) == pytest.approx(2.5e-4)
    assert pickle.loads(pickle.dumps(lr))(0.5) == pytest.approx(5e-4)
    assert ppo_kwargs_from_config({"learning_rate": 3e-4})["learning_rate"] == 3e-4
    for bad in ("lin_0", "lin_x", "exp_1e-3", -1.0):
        with pytest.raises(ValueError, match="learning_rate"):
            resolve_config("ChatteringResidual-v0", preset="tiny", hyperparams={"learning_rate": bad})
