#!/usr/bin/python3
"""An independent check of platehand's VDA 5050 messages: each JSON file in a folder,
named <subtopic>-<n>.json, against the official 2.0.0 schema of its subtopic, with
Debian's python3-jsonschema. Prints every violation and exits 1 when there is any.

usage: schema_peer.py SCHEMA_DIR MESSAGE_DIR [--expect TOPIC=COUNT ...]
"""
import argparse
import datetime
import json
import pathlib
import re
import sys

import jsonschema

# jsonschema checks "date-time" only with rfc3339-validator, which Debian does not
# package: RFC 3339's shape by its grammar, the values by the standard library.
RFC3339 = re.compile(r"^\d{4}-\d{2}-\d{2}[Tt]\d{2}:\d{2}:\d{2}(\.\d+)?([Zz]|[+-]\d{2}:\d{2})$")
FORMATS = jsonschema.FormatChecker()


@FORMATS.checks("date-time", raises=ValueError)
def is_date_time(text):
    if not isinstance(text, str):
        return True
    if not RFC3339.match(text):
        raise ValueError(f"{text!r} is not RFC 3339")
    datetime.datetime.fromisoformat(text.upper().replace("Z", "+00:00"))
    return True


def load_validators(schema_dir):
    """{subtopic: validator} for every *.schema in `schema_dir`."""
    validators = {}
    for path in sorted(pathlib.Path(schema_dir).glob("*.schema")):
        schema = json.loads(path.read_text(encoding="utf-8"))
        jsonschema.Draft202012Validator.check_schema(schema)
        validators[path.stem] = jsonschema.Draft202012Validator(schema, format_checker=FORMATS)
    return validators


def violations_of(validator, message):
    """Each violation as 'path: message'."""
    return [f"{'/'.join(str(p) for p in e.absolute_path) or '(root)'}: {e.message}" for e in validator.iter_errors(message)]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("schemas", type=pathlib.Path)
    ap.add_argument("messages", type=pathlib.Path)
    ap.add_argument("--expect", action="append", default=[], help="TOPIC=COUNT: at least COUNT messages of TOPIC")
    args = ap.parse_args()
    validators = load_validators(args.schemas)
    counts, violations = {}, 0
    for path in sorted(args.messages.glob("*.json")):
        topic = path.stem.rsplit("-", 1)[0]
        if topic not in validators:
            print(f"{path.name}: no schema for subtopic {topic!r}")
            violations += 1
            continue
        message = json.loads(path.read_text(encoding="utf-8"))
        for v in violations_of(validators[topic], message):
            print(f"{path.name}: {v}")
            violations += 1
        counts[topic] = counts.get(topic, 0) + 1
    # The check itself is checked: a first message of each subtopic with a required field
    # taken out, or its timestamp spoilt, must fail.
    for topic, validator in sorted(validators.items()):
        first = next(iter(sorted(args.messages.glob(f"{topic}-*.json"))), None)
        if first is None:
            continue
        message = json.loads(first.read_text(encoding="utf-8"))
        required = validator.schema.get("required", [])
        broken = [dict(message, timestamp="24.12.2026 10:00")]
        if required:
            broken.append({k: v for k, v in message.items() if k != required[0]})
        for b in broken:
            if validator.is_valid(b):
                print(f"{first.name}: a broken copy passed the {topic} schema: the check is blind")
                violations += 1
    for expect in args.expect:
        topic, _, n = expect.partition("=")
        if counts.get(topic, 0) < int(n):
            print(f"expected at least {n} {topic} messages, got {counts.get(topic, 0)}")
            violations += 1
    print(f"schema_peer: {sum(counts.values())} messages ({', '.join(f'{k} {v}' for k, v in sorted(counts.items()))}), "
          f"{violations} violations")
    return 1 if violations else 0


if __name__ == "__main__":
    sys.exit(main())
