"""The long variant of the disk scene keeps a jet going (slow: N = 10^4 over 40 yr, about an hour on two cores).

``make_scene("accretion_disk", variant="long")``: the mass supply feeds the
infall ring at 1e-3 solMass/yr and a tenth of the gas that enters the ionised
radius is charged there, over 40 orbits at R_in.  Measured from the
snapshots alone (:func:`diskjet.outflow.run_outflow`, as
``python -m benchmarks.bench_sustained`` prints it):

- the outflow through ``|z| = 5 R_in``, averaged over one orbit at R_in
  (1 yr), stays within +-30% of its mean over the second half of the run (a
  single snapshot holds some 50 particles in the slabs: its count noise, 15%
  rms, is what the window averages out);
- the star keeps accreting, faster than the jet carries gas away (mass
  loading between 0 and 1; observed jets carry about a tenth);
- the disk keeps at least half of its gas of t = 0 (the criterion of the
  default jet);
- the supplied mass is ``supply_rate x t`` to one particle, and
  ``mass_total - mass_supplied`` is the initial gas mass to round-off.
"""
import astropy.units as u
import numpy as np
import pytest

import diskjet
from diskjet.outflow import run_outflow, steadiness
from diskjet.scenes import make_scene


@pytest.mark.slow
def test_the_long_variant_keeps_a_steady_jet_from_a_disk_that_accretes(tmp_path):
    scene = make_scene("accretion_disk", variant="long")
    assert scene.t_end >= 20 * u.yr and scene.parameters["supply_rate"] > 0 * u.solMass / u.yr
    diskjet.run_scene(scene, tmp_path / "long", progress=False)
    result = run_outflow(tmp_path / "long")
    times = result["time"]
    second = times >= 0.5 * times[-1]
    steady = steadiness(times, result["outflow_window"], 0.5 * times[-1])
    assert steady.within(0.30), steady
    assert np.all(result["accretion_window"][second] > 0)
    assert np.all((result["loading"][second] > 0) & (result["loading"][second] < 1))
    assert np.all(result["disk"] >= 0.5 * result["disk"][0])
    ds = diskjet.open_run(tmp_path / "long")
    total = ds.diskjet.quantity("mass_total").to_value(u.solMass)
    supplied = ds.diskjet.quantity("mass_supplied").to_value(u.solMass)
    assert np.allclose(total - supplied, total[0], rtol=1e-12, atol=0)
    rate = scene.parameters["supply_rate"].to_value(u.solMass / u.yr)
    particle = result["gas"][0] / scene.parameters["n_particles"]
    assert -1e-9 * particle <= rate * times[-1] - supplied[-1] < particle * (1 + 1e-9)
