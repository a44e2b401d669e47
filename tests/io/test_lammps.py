"""LAMMPS bpm/sphere data files (dembpm.io.lammps): exact round trips, a granule out and back,
skipped sections named, malformed files refused with their line."""
import numpy as np
import pytest

from dembpm.errors import ParameterError
from dembpm.granules.external import load_granule, save_granule, to_lammps
from dembpm.granules.presets import preset
from dembpm.io import lammps


@pytest.fixture(scope="module")
def hf(shared_granule):
    return preset("HF-A"), shared_granule("HF-A")          # generate(preset("HF-A"), seed=1)


def test_a_granule_out_and_back_is_exact(hf, tmp_path):
    p, g = hf
    f = str(tmp_path / "g.data")
    save_granule(f, g, p)
    d = lammps.read(f)
    assert (len(d.atom_id), len(d.bond_id), d.n_atom_types, d.n_bond_types) == (len(g), g.n_bonds, 2, 3)
    assert np.array_equal(d.diameter, 2 * g.radius) and np.array_equal(d.position, g.position)
    assert set(d.atom_type.tolist()) == {1, 2} and set(d.bond_type.tolist()) == {1, 2, 3}
    lammps.write(str(tmp_path / "again.data"), d)
    assert (tmp_path / "again.data").read_text() == (tmp_path / "g.data").read_text()
    h = load_granule(f, p)
    assert np.array_equal(h.material, g.material) and np.array_equal(h.bond_i, g.bond_i)
    assert np.array_equal(h.bond_type, g.bond_type) and np.array_equal(h.radius, g.radius)
    # L0 from the positions, as LAMMPS sets r0: the granule's bonds were made at rest
    assert np.allclose(h.bond_length, g.bond_length, rtol=1e-12, atol=0)
    assert np.allclose(h.bond_diameter, [p.bonds[t].diameter for t in np.array(list(p.bonds))[g.bond_type]])


def test_specimen_molecules_and_densities(hf):
    p, g = hf
    d = to_lammps(g, p, molecule=np.zeros(len(g), int))
    assert np.all(d.molecule == 1) and d.density[g.material == 0][0] == p.core.density
    assert "x 100" in d.comment                                     # the mass scaling is said, not applied


def _file(tmp_path, body):
    f = tmp_path / "x.data"
    f.write_text("title\n\n" + body)
    return str(f)


GOOD = "2 atoms\n1 bonds\n1 atom types\n1 bond types\n\n0 1 xlo xhi\n0 1 ylo yhi\n0 1 zlo zhi\n\n"


def test_skipped_sections_are_named_and_bad_files_refused(tmp_path):
    atoms = "Atoms # bpm/sphere\n\n1 1 1 0.00025 800 0 0 0\n2 1 1 0.00025 800 0.00024 0 0\n\n"
    with pytest.warns(UserWarning, match="section 'Masses'"):
        d = lammps.read(_file(tmp_path, GOOD + "Masses\n\n1 1.0\n\n" + atoms + "Bonds\n\n1 1 1 2\n"))
    assert d.bond_lengths()[0] == pytest.approx(0.00024)
    with pytest.raises(ParameterError, match=r"line 15: 'x' is not a number"):
        lammps.read(_file(tmp_path, GOOD + atoms.replace("0.00024 0 0", "x 0 0") + "Bonds\n\n1 1 1 2\n"))
    with pytest.raises(ParameterError, match="header says 1 bonds, the Bonds section has 0"):
        lammps.read(_file(tmp_path, GOOD + atoms))
    with pytest.raises(ParameterError, match="bond to atom 7"):
        lammps.read(_file(tmp_path, GOOD + atoms + "Bonds\n\n1 1 1 7\n"))
    with pytest.raises(ParameterError, match="only bpm/sphere"):
        lammps.read(_file(tmp_path, GOOD + atoms.replace("bpm/sphere", "full") + "Bonds\n\n1 1 1 2\n"))
