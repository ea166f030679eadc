"""Vehicle files: the shipped numbers, their scaling from REMUS, and validation at the door."""
from __future__ import annotations

import dataclasses

import pytest
import yaml

from rudder_fd.errors import VehicleError
from rudder_fd.sim.vehicle import (VEHICLE_DIR, load_vehicle, scale_from_remus, vehicle_from_dict,
                                   vehicle_names)


def test_presets_load_with_their_cited_numbers():
    assert vehicle_names() == ['remus100', 'sailfish210']
    s = load_vehicle('sailfish210')
    assert (s.hull.length_m, s.hull.mass_kg, s.hull.rho_kgm3) == (2.85, 70.0, 1024.0)      # Table 2
    assert (s.fins.area_m2, s.propeller.diameter_m, s.propeller.n_max_rps) == (0.01675, 0.21, 50.0)
    assert s.fins.max_deg == 40.0 and s.servo.stall_current_a == 2.5                   # Eq. 8, 3.5.1
    r = load_vehicle('remus100')
    assert (r.hull.mass_kg, r.hull.buoyancy_n, r.hull.inertia_kgm2) == (30.48, 306.0, (0.177, 3.45, 3.45))
    # one fin pair reproduces Prestero's lumped fin lift Y_uudr = 9.64 kg/m and M_uuds = -6.15 kg
    assert 2 * r.fin_lift_coefficient() == pytest.approx(9.64, rel=1e-3)
    assert 2 * r.fin_lift_coefficient() * r.fins.x_m == pytest.approx(-6.15, rel=2e-3)
    # body lift + Munk moment + fins = Prestero's combined M_uw = +24.0 kg
    munk = -(r.added_mass.Z_wdot - r.added_mass.X_udot)
    assert r.damping.M_uw + munk + 2 * r.fin_lift_coefficient() * r.fins.x_m == pytest.approx(24.0, abs=0.1)


def test_sailfish_coefficients_are_remus_scaled():
    s, r = load_vehicle('sailfish210'), load_vehicle('remus100')
    scaled = scale_from_remus(r, s.hull.length_m, s.hull.diameter_m, s.hull.rho_kgm3)
    for section in (s.added_mass, s.damping):
        for f in dataclasses.fields(section):
            assert getattr(section, f.name) == pytest.approx(scaled[f.name], rel=1e-3, abs=1e-6), f.name


def _raw(name='sailfish210'):
    return yaml.safe_load((VEHICLE_DIR / f'{name}.yaml').read_text())


@pytest.mark.parametrize('edit, match', [
    (lambda d: d['fins'].update(layout='star'), r'fins\.layout: must be one of cross, x'),
    (lambda d: d['fins'].update(max_deg=90), r'fins\.max_deg: must be <= 60'),
    (lambda d: d['fins'].update(x_m=0.5), r'fins\.x_m: must be < 0, got 0.5 \(fins sit aft'),
    (lambda d: d['hull'].update(mass_kg=-1), r'hull\.mass_kg: must be > 0'),
    (lambda d: d['hull'].update(mass_kg='heavy'), r"hull\.mass_kg: must be a number, got 'heavy'"),
    (lambda d: d['hull'].update(mass_kg=float('nan')), r'hull\.mass_kg: must be finite'),
    (lambda d: d['hull'].update(cg_m=[0, 0]), r'hull\.cg_m: must be a list of 3 numbers'),
    (lambda d: d['hull'].update(buoyancy_n=2000.0), r'hull\.buoyancy_n: .* more than 20 %'),
    (lambda d: d['damping'].update(X_uuu=1.0), r'damping\.X_uuu: unknown key'),
    (lambda d: d.pop('propeller'), r'propeller: missing section'),
    (lambda d: d['sensors'].pop('current_noise_a'), r'sensors\.current_noise_a: missing'),
    (lambda d: d.update(color='red'), r'color: unknown key'),
])
def test_bad_vehicle_files_name_the_field(edit, match):
    data = _raw()
    edit(data)
    with pytest.raises(VehicleError, match=match) as info:
        vehicle_from_dict(data, 'bad.yaml')
    assert '\n' not in str(info.value)
    assert str(info.value).startswith("vehicle 'bad.yaml': ")


def test_unknown_preset_and_missing_or_broken_file(tmp_path):
    with pytest.raises(VehicleError, match="unknown vehicle 'sailfish'; presets are remus100, sailfish210"):
        load_vehicle('sailfish')
    with pytest.raises(VehicleError, match='does not exist'):
        load_vehicle(tmp_path / 'nope.yaml')
    broken = tmp_path / 'broken.yaml'
    broken.write_text('hull: [1, 2\n')
    with pytest.raises(VehicleError, match=r"'broken.yaml': not valid YAML at line \d"):
        load_vehicle(broken)
    listy = tmp_path / 'list.yaml'
    listy.write_text('- 1\n- 2\n')
    with pytest.raises(VehicleError, match='must be a mapping'):
        load_vehicle(listy)
