"""What the end-to-end tests that drive make as a user would share: make run in the source
folder with a given build folder, outside any enclosing make, and a CSV file read whole."""
import csv
import os
import subprocess


def make(source, build, *args):
    """make -C source -j2 with BUILD=build and Debian's python3, the build taken as made (the
    test's prerequisite, not the target's); none of an enclosing make's or user's variables."""
    environment = {k: v for k, v in os.environ.items()
                   if k not in ("MAKEFLAGS", "MAKELEVEL", "MFLAGS", "LAUNCH", "SEEDS")}
    return subprocess.run(["make", "--no-print-directory", "-C", source, "-j2", "-o", "build",
                           f"BUILD={build}", "PYTHON=/usr/bin/python3", *args],
                          capture_output=True, text=True, env=environment)


def read_csv(path):
    """(the header's column names, the rows as dicts)."""
    with open(path, newline="", encoding="utf-8") as f:
        reader = csv.DictReader(f)
        return reader.fieldnames, list(reader)
