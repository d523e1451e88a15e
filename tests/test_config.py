import pytest

from brain.config import BrainConfig, ConfigError, config_from_dict, example_config_path, load_config


def test_example_config_documents_every_key_with_its_default():
    assert load_config(example_config_path()) == BrainConfig()
    text = example_config_path().read_text()
    for section, value in BrainConfig().__dict__.items():
        assert f"\n{section}:" in text
        for key in value.__dict__:
            assert f"  {key}:" in text, key


@pytest.mark.parametrize(
    "data, message",
    [
        ({"robot": {"prot": "x"}}, "robot.prot: unknown key"),
        ({"training": {"step_mm": -5}}, "training.step_mm: must be > 0"),
        ({"training": {"step_mm": "far"}}, "training.step_mm: expected a number"),
        ({"navigation": {"epsilon": 2}}, "navigation.epsilon: must be between 0 and 1"),
        ({"processing": {"method": "dbscan"}}, "processing.method: expected one of"),
        ({"processing": {"clusters": "many"}}, "processing.clusters: expected a positive number or auto"),
        ({"sim": {"realtime": "yes"}}, "sim.realtime: expected true or false"),
        ({"brian": {}}, "brian: unknown section"),
        ([1, 2], "top level must be a mapping"),
    ],
)
def test_bad_values_name_the_key(data, message):
    with pytest.raises(ConfigError, match=message):
        config_from_dict(data, "robot.yaml")


def test_yaml_errors_name_file_and_line(tmp_path):
    path = tmp_path / "robot.yaml"
    path.write_text("robot:\n  port: [unclosed\n")
    with pytest.raises(ConfigError, match=r"robot.yaml:\d+: not valid YAML"):
        load_config(path)
    with pytest.raises(ConfigError, match="cannot read the config"):
        load_config(tmp_path / "missing.yaml")


def test_overrides_are_validated():
    config = BrainConfig().with_overrides(training={"step_mm": 1000}, processing={"clusters": 300})
    assert config.training.step_mm == 1000.0 and config.processing.clusters == "300"
    with pytest.raises(ConfigError, match="training.step_mm"):
        BrainConfig().with_overrides(training={"step_mm": 0})
