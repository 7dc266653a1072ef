"""Validates JSON files against a JSON Schema (draft 2020-12) with the `jsonschema` package
from .venv (scripts/setup-python.sh), as an editor would.

usage: validate_json_schema.py SCHEMA FILE...
Prints one line per file, "valid" or the first error with its JSON path, and exits 0 only
when every file is valid.
"""
import json
import sys

import jsonschema


def main():
    if len(sys.argv) < 3:
        print(__doc__, file=sys.stderr)
        return 2
    with open(sys.argv[1]) as f:
        schema = json.load(f)
    jsonschema.Draft202012Validator.check_schema(schema)
    validator = jsonschema.Draft202012Validator(schema)
    failures = 0
    for path in sys.argv[2:]:
        with open(path) as f:
            doc = json.load(f)
        error = jsonschema.exceptions.best_match(validator.iter_errors(doc))
        if error is None:
            print('%s: valid' % path)
            continue
        failures += 1
        print('%s: %s: %s' % (path, error.json_path, error.message))
    return 1 if failures else 0


if __name__ == '__main__':
    sys.exit(main())
