"""The loading stages as stages/declarations.json declares them; the C++ stages compile in the
same file, so the make rules' stamp groups and side-study kinds cannot drift from what the
stages read."""
import json
import os

PATH = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "stages",
                    "declarations.json")


def stages():
    with open(PATH, encoding="utf-8") as f:
        return json.load(f)["stages"]


def stamp_groups():
    """{use name: the configuration sections it reads}: one stamp per group, so that a stage
    re-runs exactly when a section it reads changes."""
    return {use["name"]: list(use["sections"]) for stage in stages() for use in stage["uses"]}


def study_kinds():
    """{side-study stage kind: (executable, stamp group)}."""
    return {use["study_kind"]: (stage["executable"], use["name"])
            for stage in stages() for use in stage["uses"] if use.get("study_kind")}
