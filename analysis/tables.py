"""Reading the tables that dem-series, dem-fabric and dem-inspect write into runs/<exp>/tables/.

Shared by figures.py and report.py. Standard library and numpy only. File names per checkpoint
X.h5: X.series.csv and X.lineage.json (dem-series --csv/--json), X.fabric.csv and X.fabric.json
(dem-fabric --csv/--json), X.inspect.json (dem-inspect --json). Each may also be stored
gzip-compressed, as X.series.csv.gz and so on (an ensemble's published seeds/ copies): a file
missing in plain text is read from its .gz.
"""

import csv
import gzip
import json
import math
import os

import numpy as np


def open_text(path):
    """A table file for reading as text, gzip-compressed where its name ends in .gz."""
    if path.endswith(".gz"):
        return gzip.open(path, "rt", newline="", encoding="utf-8")
    return open(path, newline="", encoding="utf-8")


class Series:
    """One lineage's sampled series: every column as a float array, plus `stage` (names) and
    `segment` (index of the series in the lineage) per row."""

    def __init__(self, path):
        with open_text(path) as f:
            reader = csv.reader(f)
            header = next(reader)
            rows = list(reader)
        if header[:2] != ["stage", "segment"]:
            raise ValueError(f"{path}: not a dem-series table (header {header[:2]})")
        self.path = path
        self.columns = header
        self.stage = np.array([r[0] for r in rows], dtype=object)
        self.segment = np.array([int(r[1]) for r in rows], dtype=int)
        self.data = {}
        for k, name in enumerate(header[2:], start=2):
            self.data[name] = np.array(
                [float(r[k]) if r[k] != "" else math.nan for r in rows], dtype=float
            )

    def __getitem__(self, column):
        return self.data[column]

    def segments(self):
        """(index, stage name) of every segment, oldest first."""
        seen = []
        for index, name in zip(self.segment, self.stage):
            if not seen or seen[-1][0] != index:
                seen.append((int(index), str(name)))
        return seen

    def segment_rows(self, index):
        return self.segment == index

    def last_segment(self, name=None, prefix=None):
        """Row mask of the last segment called `name` (or starting with `prefix`); None if
        there is none."""
        for index, stage in reversed(self.segments()):
            if (name is not None and stage == name) or (
                prefix is not None and stage.startswith(prefix)
            ):
                return self.segment_rows(index)
        return None

    def rows(self, mask):
        """Columns restricted to the rows of `mask`, as a plain dict."""
        return {name: values[mask] for name, values in self.data.items()}


class Tables:
    """The table folder of one experiment, loaded lazily; missing files give None."""

    def __init__(self, folder):
        self.folder = folder
        self._cache = {}

    def path(self, state, suffix):
        """The file of `state`'s table: the plain one, else its .gz where only that exists."""
        plain = os.path.join(self.folder, f"{state}.{suffix}")
        if not os.path.exists(plain) and os.path.exists(plain + ".gz"):
            return plain + ".gz"
        return plain

    def has(self, state, suffix="series.csv"):
        return os.path.exists(self.path(state, suffix))

    def _load(self, state, suffix, loader):
        key = (state, suffix)
        if key not in self._cache:
            path = self.path(state, suffix)
            self._cache[key] = loader(path) if os.path.exists(path) else None
        return self._cache[key]

    def series(self, state):
        return self._load(state, "series.csv", Series)

    def lineage(self, state):
        return self._load(state, "lineage.json", _read_json)

    def inspect(self, state):
        return self._load(state, "inspect.json", _read_json)

    def fabric(self, state):
        return self._load(state, "fabric.json", _read_json)

    def fabric_histogram(self, state):
        return self._load(state, "fabric.csv", _read_histogram)

    def state_hash(self, state):
        for doc in (self.lineage(state), self.inspect(state), self.fabric(state)):
            if doc and doc.get("state_hash"):
                return doc["state_hash"]
        return None

    def experiment(self):
        for state in ("consolidated", "a", "specimen"):
            for doc in (self.lineage(state), self.inspect(state)):
                if doc and doc.get("experiment"):
                    return doc["experiment"]
        return None

    def residual_strain(self, state):
        doc = self.lineage(state)
        if doc and isinstance(doc.get("controller"), dict):
            value = doc["controller"].get("residual_strain")
            if isinstance(value, (int, float)):
                return float(value)
        series = self.series(state)
        return float(series["strain_zx"][-1]) if series is not None else None

    def states(self):
        """Names of the checkpoints that have a series table."""
        names = []
        for entry in sorted(os.listdir(self.folder)) if os.path.isdir(self.folder) else []:
            for suffix in (".series.csv", ".series.csv.gz"):
                if entry.endswith(suffix) and entry[: -len(suffix)] not in names:
                    names.append(entry[: -len(suffix)])
        return sorted(names)

    def residual_states(self):
        """[a] and the branch states [b]... in the order the branches were taken: a first, then
        every sheared state by the length of its lineage."""
        found = []
        for name in self.states():
            doc = self.lineage(name)
            kind = doc.get("kind") if doc else None
            if name == "a" or kind == "sheared":
                found.append((0 if name == "a" else len(doc.get("segments", [])), name))
        return [name for _, name in sorted(found)]


def _read_json(path):
    with open_text(path) as f:
        return json.load(f)


def _read_histogram(path):
    with open_text(path) as f:
        reader = csv.DictReader(f)
        rows = list(reader)
    return {key: np.array([float(r[key]) for r in rows]) for key in reader.fieldnames}


def cyclic_rows(tables):
    """The cyclic stage's rows of a.series.csv (dict of arrays), or None."""
    series = tables.series("a")
    if series is None:
        return None
    mask = series.last_segment(name="cyclic")
    return series.rows(mask) if mask is not None else None


def reference_pressure(tables):
    """p'_0 (Pa): the mean stress at the end of consolidation, else the cyclic stage's first."""
    doc = tables.lineage("consolidated") or tables.lineage("a")
    if doc and isinstance(doc.get("controller"), dict):
        p0 = doc["controller"].get("p0")
        if isinstance(p0, (int, float)) and p0 > 0:
            return float(p0)
    rows = cyclic_rows(tables)
    return float(rows["p"][0]) if rows is not None and len(rows["p"]) else None


def reversal_indices(strain):
    """Indices of the samples at which the sampled strain changes direction (the cyclic stage
    samples exactly at each reversal, so these are the reversal steps)."""
    d = np.diff(strain)
    direction = np.sign(d)
    # Carry the last non-zero direction through flat stretches.
    for k in range(1, len(direction)):
        if direction[k] == 0:
            direction[k] = direction[k - 1]
    return [k for k in range(1, len(direction)) if direction[k] != 0 and direction[k] != direction[k - 1]]


def shear_amplitude(rows):
    """tau_amp (Pa) of the cyclic stage: the median |tau| at the reversals that tau triggered,
    as soon as |tau| reached its amplitude. A flowing specimen reaches cyclic.max_strain with
    little or no stress, so reversals below 0.9 of the largest |tau| at a reversal are those of
    the cap and are left out."""
    reversals = reversal_indices(rows["strain_zx"])
    if not reversals:
        return None
    at_reversals = np.abs(rows["tau"][reversals])
    return float(np.median(at_reversals[at_reversals >= 0.9 * at_reversals.max()]))


def value_at_strain(strain, values, target):
    """Linear interpolation of `values` at |strain| = |target| along a monotonic path starting
    at 0: the first crossing of the target; None if the path does not reach it."""
    s = np.asarray(strain) * np.sign(target)
    goal = abs(target)
    for k in range(1, len(s)):
        if s[k] >= goal:
            span = s[k] - s[k - 1]
            w = (goal - s[k - 1]) / span if span > 0 else 1.0
            return float(values[k - 1] + w * (values[k] - values[k - 1]))
    return None


LADDER_SENSES = ("pos", "neg")  # the shear's direction, as the DAG names mono_<state>_pos/neg


def ladder_folder(start, sense="pos"):
    """A rate ladder's folder under the run folder, as experiments/studies/rate-ladder.json names
    it: rate-check/ladder-<start>-<sense> (start: the checkpoint it shears, such as consolidated
    or recon_a; sense: pos or neg)."""
    return os.path.join("rate-check", f"ladder-{start}-{sense}")


def ladder_start_and_sense(folder):
    """(start, sense) of a folder that ladder_folder named."""
    start, _, sense = os.path.basename(folder.rstrip("/"))[len("ladder-"):].rpartition("-")
    return start, sense


def ladder_folders(run):
    """The rate ladders measured in a run folder (relative paths), the shear after consolidation
    first, then the others by name."""
    root = os.path.join(run, "rate-check")
    if not os.path.isdir(root):
        return []
    names = [n for n in os.listdir(root) if n.startswith("ladder-") and n.rpartition("-")[2]
             in LADDER_SENSES and os.path.isdir(os.path.join(root, n))]
    names.sort(key=lambda n: (not n.startswith("ladder-consolidated-"), n))
    return [os.path.join("rate-check", n) for n in names]
