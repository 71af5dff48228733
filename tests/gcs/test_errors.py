"""Every ground-station error reads as one printable line, whatever data it quotes."""

import json

import pytest

from gcs.errors import FileFormatError, GcsError
from gcs.ident.model_file import read_model

pytestmark = pytest.mark.timeout(120)


@pytest.mark.timeout(10)
def test_control_characters_in_quoted_data_are_escaped():
    err = FileFormatError("plan.json", 3, "name\n", "bad value 'a\r\nb\x00' (°)")
    text = str(err)
    assert "\n" not in text and "\r" not in text and "\x00" not in text
    assert text == "plan.json, line 3, field 'name\\n': bad value 'a\\r\\nb\\x00' (°)"


@pytest.mark.timeout(10)
def test_plain_messages_are_unchanged():
    assert str(GcsError("no heartbeat from system 3")) == "no heartbeat from system 3"


@pytest.mark.timeout(10)
def test_model_file_with_a_newline_in_a_key_is_refused_on_one_line(tmp_path):
    # found by hypothesis in CI: a transfer-function entry whose key holds a newline
    path = tmp_path / "model.json"
    path.write_text(json.dumps({"format": "skyloop-model", "version": 1, "inputs": [], "outputs": [],
                                "transfer_functions": [{"0\n": [None]}]}))
    with pytest.raises(GcsError) as info:
        read_model(path)
    assert "\n" not in str(info.value)
