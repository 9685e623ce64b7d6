#!/usr/bin/python3
"""The committed JSON Schemas against the committed fixtures and scenes.

The C++ tests check that the server's message checks give each fixture its documented result
and that the schemas are generated from the same tables; this test checks that a client using
only the schemas reaches the same verdicts, so the schemas, the fixtures and the server agree.
"""
import json
import pathlib
import subprocess
import sys
import unittest

import jsonschema

PROTOCOL = pathlib.Path(__file__).resolve().parents[2] / "protocol"
SCHEMA_CODES = {"unknown_field", "missing_field", "wrong_type", "out_of_range"}


def load(path):
    return json.loads(path.read_text())


def validator(name):
    schema = load(PROTOCOL / "schemas" / f"{name}.schema.json")
    jsonschema.Draft202012Validator.check_schema(schema)
    return jsonschema.Draft202012Validator(schema)


class Schemas(unittest.TestCase):
    def test_every_client_message_has_a_schema(self):
        valid = load(PROTOCOL / "fixtures/messages/valid.json")
        types = {f["message"]["type"] for f in valid}
        files = {p.name.removesuffix(".schema.json") for p in (PROTOCOL / "schemas").glob("*.schema.json")}
        self.assertEqual(files, types | {"scene"})

    def test_valid_fixtures_validate(self):
        for fixture in load(PROTOCOL / "fixtures/messages/valid.json"):
            with self.subTest(fixture["name"]):
                message = fixture["message"]
                errors = list(validator(message["type"]).iter_errors(message))
                self.assertEqual(errors, [], fixture["name"])

    def test_invalid_fixtures_fail_their_schema(self):
        checked = 0
        for fixture in load(PROTOCOL / "fixtures/messages/invalid.json"):
            message = fixture.get("message")
            if fixture["code"] not in SCHEMA_CODES or not isinstance(message, dict):
                continue
            with self.subTest(fixture["name"]):
                self.assertFalse(validator(message["type"]).is_valid(message), fixture["name"])
                checked += 1
        self.assertGreater(checked, 25)

    def test_messages_without_a_known_type_match_no_schema(self):
        for fixture in load(PROTOCOL / "fixtures/messages/invalid.json"):
            if fixture["code"] not in {"bad_message", "unknown_type"}:
                continue
            with self.subTest(fixture["name"]):
                for path in (PROTOCOL / "schemas").glob("*.schema.json"):
                    if path.name == "scene.schema.json":
                        continue
                    self.assertFalse(
                        jsonschema.Draft202012Validator(load(path)).is_valid(fixture["message"]), path.name
                    )

    def test_shipped_scenes_validate(self):
        scenes = sorted((PROTOCOL / "scenes").glob("*.json"))
        self.assertGreaterEqual(len(scenes), 6)
        for path in scenes:
            with self.subTest(path.name):
                self.assertEqual(list(validator("scene").iter_errors(load(path))), [])


class GoldenFrames(unittest.TestCase):
    def test_an_independent_encoder_writes_the_committed_bytes(self):
        result = subprocess.run(
            [sys.executable, str(PROTOCOL / "fixtures/make_frames.py"), "--check"], capture_output=True, text=True
        )
        self.assertEqual(result.returncode, 0, result.stderr)


if __name__ == "__main__":
    unittest.main()
