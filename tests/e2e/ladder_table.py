"""Prints a rate ladder's ladder.csv without its stage_s column (wall time differs from run to
run), one sorted row per line: what two runs of the same ladder must agree on.

    ladder_table.py LADDER_CSV
"""
import csv
import sys

with open(sys.argv[1], encoding="utf-8") as f:
    for row in csv.DictReader(f):
        row.pop("stage_s")
        print(sorted(row.items()))
