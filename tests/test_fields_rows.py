"""The parameter rows of the preset field components: declared once (``PRESETS``), read as declared.

``diskjet.core.lorentz.PRESETS`` names the slots of each preset's row; the
row builder and the documentation of the compiled field come from it.  These
tests hold the compiled ``preset_field`` to the table: it reads every slot the
table declares (changing any one changes the field somewhere) and nothing
after them (garbage there changes no bit), and the documentation lists each
preset with its slots.
"""
import inspect

import numpy as np
import pytest

from diskjet.core import lorentz as cl

#: a row of each preset (code units) whose every slot matters somewhere in the sample box below
BASE = {
    cl.UNIFORM: dict(Bx=1.0, By=-2.0, Bz=3.0),
    cl.TOROIDAL: dict(B0=1.0, R0=1.0, p=1.0, z0=0.1, profile=cl.PROFILE_TANH, R_in=0.3),
    cl.VERTICAL: dict(B0=1.0, R0=1.0, p=0.5, R_in=0.3),
    cl.DIPOLE: dict(mu=1.0, r_in=0.3),
    cl.SPLIT_MONOPOLE: dict(B0=1.0, R0=1.0, r_in=0.3, z0=0.1),
    cl.HOURGLASS: dict(B0=1.0, z0=0.3, k=1.0, smooth=0.0),
}
#: points of the box [-2, 2]^3, many inside the inner radii (0.3) and near the midplane
POINTS = np.concatenate([np.random.default_rng(5).uniform(-2.0, 2.0, (2000, 3)),
                         np.random.default_rng(6).uniform(-0.3, 0.3, (500, 3))])


def field(kind, row):
    out = np.empty_like(POINTS)
    cl.field_values(POINTS, np.array([kind], dtype=np.int64), row[None, :].copy(), out)
    return out


def test_every_preset_has_a_declared_row():
    assert set(BASE) == set(cl.PRESETS)
    for kind, preset in cl.PRESETS.items():
        assert getattr(cl, preset.name) == kind
        assert set(BASE[kind]) == set(preset.slots)


@pytest.mark.parametrize("kind", sorted(cl.PRESETS))
def test_the_kernel_reads_every_declared_slot(kind):
    reference = field(kind, cl.preset_row(kind, **BASE[kind]))
    for name in cl.PRESETS[kind].slots:
        changed = dict(BASE[kind])
        changed[name] = 1.5 * changed[name] + 0.25
        assert np.any(field(kind, cl.preset_row(kind, **changed)) != reference), \
            f"{cl.PRESETS[kind].name}: slot {name} is declared but changes nothing"


@pytest.mark.parametrize("kind", sorted(cl.PRESETS))
def test_the_kernel_reads_nothing_after_the_declared_slots(kind):
    row = cl.preset_row(kind, **BASE[kind])
    garbage = row.copy()
    garbage[len(cl.PRESETS[kind].slots):] = np.nan
    # exact: an unread slot cannot change a single bit
    np.testing.assert_array_equal(field(kind, garbage), field(kind, row))


def test_preset_row_places_the_slots_in_declared_order():
    row = cl.preset_row(cl.TOROIDAL, B0=1.0, R0=2.0, p=3.0, z0=4.0, profile=cl.PROFILE_SIGN, R_in=6.0)
    np.testing.assert_array_equal(row, [1.0, 2.0, 3.0, 4.0, cl.PROFILE_SIGN, 6.0, 0.0, 0.0])


@pytest.mark.parametrize("slots", [dict(B0=1.0, R0=1.0, p=0.0), dict(B0=1.0, R0=1.0, p=0.0, R_in=0.0, q=1.0)])
def test_preset_row_refuses_missing_or_unknown_slots(slots):
    with pytest.raises(ValueError, match=r"VERTICAL.*B0, R0, p, R_in"):
        cl.preset_row(cl.VERTICAL, **slots)


def test_the_documentation_lists_each_row_from_the_table():
    doc = inspect.getdoc(cl.preset_field)
    for preset in cl.PRESETS.values():
        assert f"- {preset.name}: ``{', '.join(preset.slots)}``" in doc
    assert "{preset rows}" not in doc
