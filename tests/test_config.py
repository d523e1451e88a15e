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


@pytest.mark.parametrize("text, key", [("camera: {fps: .nan}", "camera.fps"),
                                       ("training: {step_mm: .inf}", "training.step_mm"),
                                       ("training: {turn_deg: -.inf}", "training.turn_deg"),
                                       ("navigation: {epsilon: .nan}", "navigation.epsilon"),
                                       ("training: {step_mm: nan}", "training.step_mm")])
def test_non_finite_numbers_are_refused_naming_the_key(tmp_path, text, key):
    path = tmp_path / "robot.yaml"
    path.write_text(text + "\n")
    with pytest.raises(ConfigError, match=rf"robot.yaml: {key}: expected a finite number"):
        load_config(path)


def test_numbers_yaml_reads_as_strings_are_numbers(tmp_path):
    path = tmp_path / "robot.yaml"
    path.write_text("training: {step_mm: 1e3}\nnavigation: {max_actions: 2e2}\ndaemon: {memory_log_max_mb: 1E9}\n")
    config = load_config(path)
    assert config.training.step_mm == 1000.0
    assert config.navigation.max_actions == 200 and isinstance(config.navigation.max_actions, int)
    assert config.daemon.memory_log_max_mb == 1e9
    with pytest.raises(ConfigError, match="navigation.max_actions: expected a whole number"):
        config_from_dict({"navigation": {"max_actions": "2.5e0"}}, "robot.yaml")


def test_a_config_that_is_not_utf8_is_one_line_naming_the_file(tmp_path):
    path = tmp_path / "x.yaml"
    path.write_bytes(b"robot:\n  port: \xff\xfe\n")
    with pytest.raises(ConfigError, match=r"x.yaml:2: not UTF-8 text \(byte 0xff\); save the config as UTF-8"):
        load_config(path)


def test_brain_status_with_a_non_utf8_config_prints_one_line_and_exits_2(tmp_path):
    import subprocess
    import sys

    path = tmp_path / "x.yaml"
    path.write_bytes(b"robot:\n  port: \xff\xfe\n")
    done = subprocess.run([sys.executable, "-c", "from brain.cli import main; main()", "status", "--standalone",
                           "--config", str(path)], capture_output=True, text=True, timeout=60)
    assert done.returncode == 2
    assert done.stderr.strip().splitlines() == [f"error: {path}:2: not UTF-8 text (byte 0xff); save the config as UTF-8"]
