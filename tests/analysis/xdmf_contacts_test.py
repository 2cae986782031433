"""The XDMF sidecar read by a real XDMF reader (meshio), against what dem-inspect reports.

Usage: xdmf_contacts_test.py BIN_DIR  (run by CTest with Debian's python3)

Builds the tiny experiment's specimen, consolidated state and a monotonic shear from it with
the stage binaries, then reads consolidated.xmf and mono.xmf: the particles must be the
checkpoint's, the contact lines the active grain-grain contacts dem-inspect counts
(grain_contacts, P_s, P_r), each drawn between the two touching images (never across the cell),
with finite compressive normal forces.

meshio reads one Uniform grid per XDMF Domain and no spatial collection, so each grid of the
sidecar's collection is handed to it as a document of its own, written beside the checkpoint
(the HDF5 references are relative to the .xmf).
"""
import json
import os
import subprocess
import sys
import tempfile
import unittest
import xml.etree.ElementTree as ET

import meshio
import numpy as np

REPOSITORY = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
CONFIG = os.path.join(REPOSITORY, "experiments", "tiny.json")
BIN_DIR = None  # set from the command line


def run(*arguments):
    done = subprocess.run(arguments, capture_output=True, text=True)
    if done.returncode != 0:
        raise AssertionError(f"{' '.join(arguments)} exited {done.returncode}:\n{done.stderr}")
    return done.stdout


def read_grid_with_meshio(grid, folder, state):
    """meshio's reading of one grid of a sidecar, as a one-grid XDMF file in `folder`."""
    root = ET.Element("Xdmf", Version="3.0")
    ET.SubElement(root, "Domain").append(grid)
    path = os.path.join(folder, f"{state}_{grid.get('Name')}_only.xmf")
    ET.ElementTree(root).write(path)
    return meshio.read(path)


STATES = {}  # checkpoint name -> its path, filled by setUpModule
FOLDER = None


def setUpModule():
    global FOLDER
    FOLDER = tempfile.TemporaryDirectory(prefix="dem_xdmf_contacts_")
    for name, stage, arguments in (
            ("specimen", "dem-specimen", []),
            ("consolidated", "dem-consolidate", ["--in", "specimen", "--section", "consolidation"]),
            ("mono", "dem-shear", ["--in", "consolidated", "--monotonic", "+"])):
        arguments = [STATES.get(a, a) for a in arguments]
        STATES[name] = os.path.join(FOLDER.name, name + ".h5")
        run(os.path.join(BIN_DIR, stage), "--config", CONFIG, "--out", STATES[name], *arguments)


def tearDownModule():
    FOLDER.cleanup()


class SidecarChecks:
    """The checks of one checkpoint's sidecar; `state` names the checkpoint."""

    state = None

    @classmethod
    def setUpClass(cls):
        checkpoint = STATES[cls.state]
        cls.summary = json.loads(run(os.path.join(BIN_DIR, "dem-inspect"), checkpoint, "--json"))
        cls.sidecar = os.path.splitext(checkpoint)[0] + ".xmf"
        with open(CONFIG) as f:
            cls.config = json.load(f)

        domains = list(ET.parse(cls.sidecar).getroot())
        assert len(domains) == 1 and domains[0].tag == "Domain", "one Domain"
        collections = list(domains[0])
        assert len(collections) == 1, "one collection grid in the Domain"
        cls.collection = collections[0]
        cls.grids = {g.get("Name"): g for g in cls.collection}
        folder = os.path.dirname(checkpoint)
        cls.particles = read_grid_with_meshio(cls.grids["particles"], folder, cls.state)
        cls.contacts = read_grid_with_meshio(cls.grids["contacts"], folder, cls.state)

    def contact_data(self, name):
        (values,) = self.contacts.cell_data[name]
        return np.asarray(values)

    def test_structure_is_a_spatial_collection_of_particles_and_contacts(self):
        self.assertEqual(self.collection.get("GridType"), "Collection")
        self.assertEqual(self.collection.get("CollectionType"), "Spatial")
        self.assertEqual(sorted(self.grids), ["contacts", "particles"])
        for grid in self.grids.values():
            self.assertEqual(grid.get("GridType"), "Uniform")

    def test_particles_are_the_checkpoints(self):
        n = self.summary["n_particles"]
        self.assertEqual(self.particles.points.shape, (n, 3))
        (vertices,) = self.particles.cells
        self.assertEqual(vertices.type, "vertex")
        self.assertEqual(len(vertices.data), n)
        self.assertEqual(sorted(vertices.data.ravel().tolist()), list(range(n)))
        for name in ("radius", "kind", "id", "velocity", "angular_velocity"):
            self.assertEqual(len(self.particles.point_data[name]), n, name)
        self.assertEqual(int(np.sum(self.particles.point_data["kind"] == 0)),
                         self.summary["n_grains"])

    def test_one_line_per_active_grain_contact(self):
        (lines,) = self.contacts.cells
        self.assertEqual(lines.type, "line")
        self.assertGreater(self.summary["grain_contacts"], 0)
        self.assertEqual(len(lines.data), self.summary["grain_contacts"])
        self.assertEqual(len(self.contacts.points), 2 * len(lines.data))
        for name in ("normal_force", "shear_force", "sliding", "rolling_slip", "id1", "id2"):
            self.assertEqual(len(self.contact_data(name)), len(lines.data), name)

    def test_forces_are_finite_compressive_and_within_coulomb(self):
        normal = self.contact_data("normal_force")
        shear = self.contact_data("shear_force")
        self.assertTrue(np.all(np.isfinite(normal)) and np.all(normal > 0.0))
        self.assertTrue(np.all(np.isfinite(shear)) and np.all(shear >= 0.0))
        mu = self.config["material"]["mu"]
        self.assertTrue(np.all(shear <= mu * normal * (1.0 + 1e-6)))

    def particle_rows(self):
        ids = np.asarray(self.particles.point_data["id"]).astype(np.int64)
        row_of = {int(i): row for row, i in enumerate(ids)}
        first = np.array([row_of[int(i)] for i in self.contact_data("id1")])
        second = np.array([row_of[int(i)] for i in self.contact_data("id2")])
        return first, second

    def test_lines_join_grains_that_touch_and_never_cross_the_cell(self):
        first, second = self.particle_rows()
        kind = np.asarray(self.particles.point_data["kind"])
        self.assertTrue(np.all(kind[first] == 0) and np.all(kind[second] == 0), "grains only")
        (lines,) = self.contacts.cells
        start = self.contacts.points[lines.data[:, 0]]
        end = self.contacts.points[lines.data[:, 1]]
        radius = np.asarray(self.particles.point_data["radius"])
        reach = radius[first] + radius[second]
        length = np.linalg.norm(end - start, axis=1)
        self.assertTrue(np.all(length <= reach), "longer than the two radii: not touching")
        self.assertTrue(np.all(length > 0.5 * reach), "shorter than half the two radii")
        positions = self.particles.points
        # Inline numbers have 9 significant digits.
        digits = 1e-8 * np.abs(positions).max()
        np.testing.assert_allclose(start, positions[first], rtol=0, atol=digits)
        # The far end is an image of particle 2; in y and z (the Lees-Edwards offset moves x
        # only) an integer number of cell lengths from it.
        cell = np.array(self.summary["cell_lengths"])
        shift = end - positions[second]
        for axis in (1, 2):
            images = shift[:, axis] / cell[axis]
            np.testing.assert_allclose(images, np.round(images), rtol=0, atol=1e-6)
        across = np.any(np.abs(shift) > 0.5 * cell.min(), axis=1)
        self.assertGreater(int(np.sum(across)), 0,
                           "no contact crosses a periodic boundary: nothing was checked")

    def test_slip_flags_are_zero_or_one_with_dem_inspect_shares(self):
        count = self.summary["grain_contacts"]
        for name, share in (("sliding", "P_s"), ("rolling_slip", "P_r")):
            flags = self.contact_data(name)
            self.assertTrue(set(np.unique(flags).tolist()) <= {0, 1}, name)
            self.assertAlmostEqual(float(np.sum(flags)), self.summary[share] * count,
                                   delta=1e-6, msg=name)

    def test_contact_ids_are_ordered_pairs(self):
        id1, id2 = self.contact_data("id1"), self.contact_data("id2")
        self.assertTrue(np.all(id1 <= id2))


class ConsolidatedSidecar(SidecarChecks, unittest.TestCase):
    state = "consolidated"


class ShearedSidecar(SidecarChecks, unittest.TestCase):
    state = "mono"


if __name__ == "__main__":
    if len(sys.argv) < 2:
        sys.exit("usage: xdmf_contacts_test.py BIN_DIR")
    BIN_DIR = sys.argv.pop(1)
    unittest.main()
