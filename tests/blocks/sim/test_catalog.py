"""Catalogues: the bundled Gaia DR3, Tycho-2 files, cone search, density, errors."""

from __future__ import annotations

import numpy as np
import pytest

from ultrafine.blocks.sim.catalog import CatalogError, angular_distance_deg, load_gaia, load_tycho2
from ultrafine.blocks.sim.optics import Optics
from ultrafine.blocks.sim.star_field import StarField

# Two records in the CDS I/259 tyc2.dat layout ('|'-separated, 206 bytes), the second
# without a mean position (pflag X): it takes its observed position.
TYC2 = (
    "0001 00008 1| |  2.31750494|  2.23184345|  -16.3|   -9.0| 68| 73| 1.7| 1.8|1958.89|1951.94|"
    " 4|1.0|1.0|0.9|1.0|12.146|0.158|12.146|0.223|999| |         |  2.31754222|  2.23186444|"
    "1.67|1.54| 88.0|100.8| 1.8|-0.2\n"
    "0001 00013 1|X|            |            |       |       |   |   |    |    |       |       |"
    "  |   |   |   |   | 9.500|0.030| 9.000|0.020|999| |         |  1.12558209|  2.26739400|"
    "1.81|1.52| 10.0| 11.0| 1.1| 1.2\n"
)


def test_tycho2_records(tmp_path):
    path = tmp_path / "tyc2.dat"
    path.write_text(TYC2)
    cat = load_tycho2(path)
    assert len(cat) == 2 and cat.epoch == 2000.0
    i = int(np.argmin(cat.ra_deg))  # the pflag X star, at its observed position
    assert cat.ra_deg[i] == pytest.approx(1.12558209) and cat.pmra_mas_yr[i] == 0.0
    assert cat.mag[i] == pytest.approx(9.0 - 0.090 * 0.5)  # V = VT - 0.090 (BT - VT)
    j = 1 - i
    assert cat.dec_deg[j] == pytest.approx(2.23184345) and cat.pmra_mas_yr[j] == -16.3


def test_tycho2_errors_name_file_and_line(tmp_path):
    with pytest.raises(CatalogError, match=r"tyc2\.dat: no such Tycho-2 file \(expected CDS I/259"):
        load_tycho2(tmp_path / "tyc2.dat")
    bad = tmp_path / "bad.dat"
    bad.write_text(TYC2 + "this is not a catalogue\n")
    with pytest.raises(CatalogError, match=r"bad\.dat:3: expected a Tycho-2 record"):
        load_tycho2(bad)


def test_gaia_bundle_and_cone_search():
    cat = load_gaia()
    assert len(cat) > 400_000 and cat.mag.max() <= 10.0
    cone = cat.cone(30.0, 30.0, 1.0)
    brute = angular_distance_deg(cat.ra_deg, cat.dec_deg, 30.0, 30.0) <= 1.0
    assert len(cone) == int(brute.sum()) > 5
    assert np.all(np.isin(cone.ids, cat.ids[brute]))


def test_gaia_file_errors(tmp_path):
    with pytest.raises(CatalogError, match="no such catalogue file"):
        load_gaia(tmp_path / "x.bin")
    (tmp_path / "junk.bin").write_bytes(b"NOPE" + bytes(40))
    with pytest.raises(CatalogError, match="byte 0: expected magic b'GDR3'"):
        load_gaia(tmp_path / "junk.bin")


def test_proper_motion_moves_stars_to_the_epoch():
    cat = load_gaia()
    fast = int(np.argmax(np.abs(cat.pmdec_mas_yr)))
    ra, dec = cat.ra_deg[fast], cat.dec_deg[fast]
    later = cat.cone(ra, dec, 0.5, epoch=cat.epoch + 100)
    k = int(np.flatnonzero(later.ids == cat.ids[fast])[0])
    assert later.dec_deg[k] - dec == pytest.approx(cat.pmdec_mas_yr[fast] * 100 / 3.6e6, rel=1e-6)


def test_star_counts_follow_catalogue_density():
    rng = np.random.default_rng(3)
    o = Optics()
    counts = []
    for _ in range(60):
        ra, dec = rng.uniform(0, 360), np.degrees(np.arcsin(rng.uniform(-1, 1)))
        counts.append(StarField(o, "gaia", ra, dec, 0.0, 10.0, 2016.0, 1e8).in_view)
    density = len(load_gaia()) / 41253.0  # stars per square degree, whole sky
    expected = density * 1.5 * 0.844
    assert expected == pytest.approx(14.8, abs=0.5)
    assert np.mean(counts) == pytest.approx(expected, rel=0.35)
