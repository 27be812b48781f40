"""Validates a JSON document (argv[2]) against a JSON Schema (argv[1]); exit 1 with the error."""
import json
import sys

import jsonschema

with open(sys.argv[1]) as s, open(sys.argv[2]) as d:
    try:
        jsonschema.validate(json.load(d), json.load(s))
    except jsonschema.ValidationError as e:
        print("schema violation:", e.message, "at", "/".join(str(p) for p in e.absolute_path))
        sys.exit(1)
print("valid kiln-dump/1 report")
