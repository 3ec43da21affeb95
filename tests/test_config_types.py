"""Config values are type-checked where they are read, and the error names the file and the key
(docs/method.md#value-types)."""

from __future__ import annotations

import dataclasses
from typing import Literal, Optional

import pytest

from fastsegm.config_files import ConfigTypeError, check_value, dataclass_from_mapping, read_yaml_mapping


@dataclasses.dataclass(frozen=True)
class Settings:
    batch_size: int = 4
    lr: float = 1e-3
    hflip: bool = True
    name: str = "x"
    epochs: float | None = None
    sizes: tuple[int, ...] = (1, 2)
    mode: Literal["a", "b"] = "a"
    clip: Optional[float] = 10.0


def read(tmp_path, text: str) -> Settings:
    path = tmp_path / "my.yaml"
    path.write_text(text)
    return dataclass_from_mapping(Settings, read_yaml_mapping(path, "test config"), str(path), "test")


@pytest.mark.parametrize("text, key, expected", [
    ("batch_size: 2.5", "batch_size", "must be an integer, got 2.5"),
    ("batch_size: true", "batch_size", "must be an integer, got true"),
    ('hflip: "no"', "hflip", "must be true or false, got the string 'no'; write true or false, without quotes"),
    ("hflip: 1", "hflip", "must be true or false, got 1"),
    ("lr: fast", "lr", "must be a number, got the string 'fast'"),
    ('lr: "0.1"', "lr", "write the number without quotes"),
    ("name: 3", "name", "must be a string, got 3"),
    ("sizes: [1, x]", "sizes", "must be a list of integers"),
    ("sizes: 3", "sizes", "must be a list of integers"),
    ("mode: c", "mode", "must be one of 'a', 'b'"),
    ("epochs: yes", "epochs", "must be a number or null, got true"),
])
def test_a_value_of_the_wrong_type_names_the_file_the_key_and_the_type(tmp_path, text, key, expected):
    with pytest.raises(ConfigTypeError) as info:
        read(tmp_path, text)
    message = str(info.value)
    assert message.startswith(f"{tmp_path / 'my.yaml'}: test option {key!r} ")
    assert expected in message


def test_values_of_the_right_type_are_taken_and_converted(tmp_path):
    settings = read(tmp_path, "batch_size: 8\nlr: 1\nhflip: false\nepochs: 2\nsizes: [3, 4]\nmode: b\nclip: null")
    assert settings == Settings(batch_size=8, lr=1.0, hflip=False, epochs=2.0, sizes=(3, 4), mode="b", clip=None)
    assert isinstance(settings.lr, float) and isinstance(settings.sizes, tuple)


def test_pyyaml_exponent_strings_are_read_as_the_number_they_spell(tmp_path):
    # PyYAML (YAML 1.1) reads 1e-3 as the string "1e-3"; 1.0e-3 is a float.
    assert read_yaml_mapping_value(tmp_path, "lr: 1e-3") == "1e-3"
    assert read(tmp_path, "lr: 1e-3").lr == pytest.approx(1e-3)
    assert read(tmp_path, "lr: 5E+2").lr == 500.0
    assert read(tmp_path, "lr: 1.0e-3").lr == pytest.approx(1e-3)
    with pytest.raises(ConfigTypeError, match="'batch_size' must be an integer, got the string '1e3'"):
        read(tmp_path, "batch_size: 1e3")


def read_yaml_mapping_value(tmp_path, text: str):
    path = tmp_path / "raw.yaml"
    path.write_text(text)
    return next(iter(read_yaml_mapping(path, "raw").values()))


def test_unknown_keys_are_still_refused_with_the_known_ones(tmp_path):
    with pytest.raises(ValueError, match=r"unknown test option\(s\) \['bacth_size'\]; known: \["):
        read(tmp_path, "bacth_size: 4")


def test_check_value_names_where():
    assert check_value(3, float, "x") == 3.0
    with pytest.raises(ValueError, match="^here.key must be an integer or null, got the string 'a'$"):
        check_value("a", Optional[int], "here.key")


def test_the_pretrain_and_finetune_configs_check_their_fields(tmp_path):
    from fastsegm.baselines.schedule import FinetuneConfig
    from fastsegm.models.pretrain import PretrainConfig

    with pytest.raises(ValueError, match="p.yaml: pretrain option 'batch_size' must be an integer, got 2.5"):
        PretrainConfig.from_mapping({"batch_size": 2.5}, "p.yaml")
    with pytest.raises(ValueError, match="p.yaml: pretrain option 'hflip' must be true or false"):
        PretrainConfig.from_mapping({"hflip": "no"}, "p.yaml")
    assert PretrainConfig.from_mapping({"lr": "1e-3"}, "p.yaml").lr == pytest.approx(1e-3)
    with pytest.raises(ValueError, match="f.yaml: finetune option 'momentum' must be a number, got the string"):
        FinetuneConfig.from_mapping({"momentum": "high"}, "f.yaml")


def test_the_method_config_checks_heads_and_extraction_values():
    from fastsegm.heads.config import resolve_config
    from fastsegm.protocols.method_config import resolve_protocol_config

    with pytest.raises(ValueError, match=r"heads config: rpn.M must be an integer, got 300.5"):
        resolve_config({"rpn": {"M": 300.5}})
    with pytest.raises(ValueError, match=r"heads config: normalization.centred must be true or false"):
        resolve_config({"normalization": {"centred": "no"}})
    resolved = resolve_config({"rpn": {"sigma": 5, "lambda": "1e-3"}})
    assert resolved["rpn"]["sigma"] == 5 and isinstance(resolved["rpn"]["sigma"], int)  # stored as written
    assert resolved["rpn"]["lambda"] == pytest.approx(1e-3)
    with pytest.raises(ValueError, match=r"method config for ours on synth_ycbv: extraction.float16 must be true or false"):
        resolve_protocol_config({"defaults": {"extraction": {"float16": "no"}}}, "synth_ycbv", "ours")
