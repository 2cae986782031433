"""What the end-to-end tests that drive make as a user would share: make run in the source
folder with a given build folder, outside any enclosing make, a stage binary run with its
error's tail as the failure, and a CSV file read whole."""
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


def stage(bin_dir, executable, *args):
    """bin_dir/executable with args; an AssertionError with the end of its stderr where it
    fails."""
    done = subprocess.run([os.path.join(bin_dir, executable), *args], capture_output=True,
                          text=True)
    if done.returncode != 0:
        raise AssertionError(f"{executable} {' '.join(args)} failed: {done.stderr.strip()[-400:]}")
    return done


def read_csv(path):
    """(the header's column names, the rows as dicts)."""
    with open(path, newline="", encoding="utf-8") as f:
        reader = csv.DictReader(f)
        return reader.fieldnames, list(reader)
