#!/usr/bin/env python3
"""A validator for the subset of JSON Schema (draft 2020-12) that docs/fit_report.schema.json uses,
written for the tests (Python's standard library has none):

    type (object, array, string, number, integer, boolean, null), properties, required,
    additionalProperties (false or a schema), items, minItems, maxItems, minimum, maximum, enum,
    const, $ref (to "#/$defs/..." of the root), $defs, and the annotations $schema, title,
    description.

Any other keyword is an error (so a schema never asks for a check this does not make). A number
is an integer when it has no fractional part, as the specification says; booleans are not numbers.

    tests/json_schema.py SCHEMA FILE...    # exit 0 when every FILE is valid, 1 with the reasons
"""
import json
import sys

ANNOTATIONS = {"$schema", "title", "description", "$defs"}
CHECKS = {"type", "properties", "required", "additionalProperties", "items", "minItems", "maxItems", "minimum",
          "maximum", "enum", "const", "$ref"}


def type_ok(value, name):
    if name == "object":
        return isinstance(value, dict)
    if name == "array":
        return isinstance(value, list)
    if name == "string":
        return isinstance(value, str)
    if name == "boolean":
        return isinstance(value, bool)
    if name == "null":
        return value is None
    if isinstance(value, bool):
        return False
    if name == "number":
        return isinstance(value, (int, float))
    if name == "integer":
        return isinstance(value, int) or (isinstance(value, float) and value.is_integer())
    raise ValueError("unknown type %r in the schema" % name)


def equal(a, b):
    # JSON equality: 1 and 1.0 are equal, true and 1 are not.
    if isinstance(a, bool) or isinstance(b, bool):
        return type(a) is type(b) and a == b
    return a == b


def validate(value, schema, root, path, errors):
    unknown = set(schema) - CHECKS - ANNOTATIONS
    if unknown:
        raise ValueError("schema at %s uses keywords this validator does not know: %s" % (path, sorted(unknown)))
    if "$ref" in schema:
        ref = schema["$ref"]
        if not ref.startswith("#/$defs/"):
            raise ValueError("unsupported $ref %r" % ref)
        validate(value, root["$defs"][ref[len("#/$defs/"):]], root, path, errors)
    if "type" in schema and not type_ok(value, schema["type"]):
        errors.append("%s: %s is not of type %s" % (path, json.dumps(value)[:60], schema["type"]))
        return
    if "const" in schema and not equal(value, schema["const"]):
        errors.append("%s: %s is not %s" % (path, json.dumps(value)[:60], json.dumps(schema["const"])))
    if "enum" in schema and not any(equal(value, e) for e in schema["enum"]):
        errors.append("%s: %s is not one of %s" % (path, json.dumps(value)[:60], json.dumps(schema["enum"])))
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        if "minimum" in schema and value < schema["minimum"]:
            errors.append("%s: %r is below the minimum %r" % (path, value, schema["minimum"]))
        if "maximum" in schema and value > schema["maximum"]:
            errors.append("%s: %r is above the maximum %r" % (path, value, schema["maximum"]))
    if isinstance(value, dict):
        props = schema.get("properties", {})
        for key in schema.get("required", []):
            if key not in value:
                errors.append("%s: missing required property %r" % (path, key))
        for key, item in value.items():
            if key in props:
                validate(item, props[key], root, path + "/" + key, errors)
            elif "additionalProperties" in schema:
                extra = schema["additionalProperties"]
                if extra is False:
                    errors.append("%s: property %r is not allowed" % (path, key))
                elif isinstance(extra, dict):
                    validate(item, extra, root, path + "/" + key, errors)
    if isinstance(value, list):
        if "minItems" in schema and len(value) < schema["minItems"]:
            errors.append("%s: %d items, at least %d required" % (path, len(value), schema["minItems"]))
        if "maxItems" in schema and len(value) > schema["maxItems"]:
            errors.append("%s: %d items, at most %d allowed" % (path, len(value), schema["maxItems"]))
        if "items" in schema:
            for i, item in enumerate(value):
                validate(item, schema["items"], root, "%s/%d" % (path, i), errors)


def errors_of(document, schema):
    errors = []
    validate(document, schema, schema, "", errors)
    return errors


def main(argv):
    if len(argv) < 3:
        print(__doc__.strip().split("\n\n")[-1].strip(), file=sys.stderr)
        return 2
    with open(argv[1]) as f:
        schema = json.load(f)
    bad = 0
    for path in argv[2:]:
        try:
            with open(path) as f:
                doc = json.load(f)
        except ValueError as e:
            print("%s: not JSON: %s" % (path, e))
            bad += 1
            continue
        errs = errors_of(doc, schema)
        for e in errs[:10]:
            print("%s: %s" % (path, e))
        bad += bool(errs)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
