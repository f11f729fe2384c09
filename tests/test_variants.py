"""Scene variants: named settings registered with a scene (``diskjet run --variant long``).

A variant's settings sit under the scene file's own values and ``--set``; the
resolved scene writes them out (and names the variant), so the output
directory's ``scene.toml`` repeats the run; an unknown name is refused with
the valid ones.
"""
import tomllib

import astropy.units as u
import pytest

from diskjet.cli import main
from diskjet.scenes import SCENES, load_scene, make_scene, register

from test_resolved_scene import assert_same_scene


def test_a_variant_sets_its_values_and_the_resolved_file_repeats_it(tmp_path):
    variant = SCENES["accretion_disk"].variants["long"]
    scene = make_scene("accretion_disk", variant="long")
    assert scene.variant == "long"
    assert scene.t_end == u.Quantity(variant.run["t_end"]) and scene.t_end >= 20 * u.yr
    assert scene.parameters["supply_rate"] == u.Quantity(variant.parameters["supply_rate"])
    assert scene.parameters["supply_rate"].value > 0 and scene.run["block"] is variant.run["block"]
    document = tomllib.loads(scene.resolved_text())
    assert document["variant"] == "long" and u.Quantity(document["run"]["t_end"]) == scene.t_end
    path = tmp_path / "scene.toml"
    path.write_text(scene.resolved_text(), encoding="utf-8")
    again = load_scene(path)
    assert_same_scene(scene, again)
    assert again.variant == "long" and again.resolved_text() == scene.resolved_text()
    # the same from the command line's path: a built-in name and --variant
    assert_same_scene(scene, load_scene("accretion_disk", variant="long"))


def test_given_values_win_over_the_variant(tmp_path):
    scene = make_scene("accretion_disk", variant="long", supply_rate=2e-3 * u.solMass / u.yr, t_end=1 * u.yr)
    assert scene.parameters["supply_rate"] == 2e-3 * u.solMass / u.yr and scene.t_end == 1 * u.yr
    scene = load_scene("accretion_disk", overrides=['run.t_end="3 yr"', "ionised_inflow=0.5"], variant="long")
    assert scene.t_end == 3 * u.yr and scene.parameters["ionised_inflow"] == 0.5
    assert scene.run["n_snapshots"] == SCENES["accretion_disk"].variants["long"].run["n_snapshots"]
    # a file's own [run] table, former key names included, wins too
    path = tmp_path / "file.toml"
    path.write_text('scene = "accretion_disk"\nvariant = "long"\n[run]\nblock_steps = false\n', encoding="utf-8")
    with pytest.warns(FutureWarning, match="block_steps"):
        scene = load_scene(path)
    assert scene.run["block"] is False and scene.t_end >= 20 * u.yr


@pytest.mark.parametrize("call, message", [
    (lambda: make_scene("accretion_disk", variant="lng"),
     r"variant: scene 'accretion_disk' has no variant 'lng'; did you mean 'long'\? \(its variants: long\)"),
    (lambda: load_scene("accretion_disk", variant="short"), r"--variant: .* no variant 'short' \(its variants: long\)"),
    (lambda: load_scene("sedov", variant="long"),
     r"--variant: scene 'sedov' has no variant 'long' \(its variants: none\)"),
])
def test_an_unknown_variant_is_refused_with_the_valid_names(call, message):
    with pytest.raises(ValueError, match=message):
        call()


def test_a_file_and_the_command_line_must_agree_on_the_variant(tmp_path):
    path = tmp_path / "file.toml"
    path.write_text('scene = "accretion_disk"\nvariant = "long"\n', encoding="utf-8")
    assert load_scene(path, variant="long").variant == "long"
    with pytest.raises(ValueError, match="'long' was asked for, but the scene file .* is variant 'lung'"):
        path.write_text('scene = "accretion_disk"\nvariant = "lung"\n', encoding="utf-8")
        load_scene(path, variant="long")


def test_variants_of_unknown_parameters_are_refused_when_registered():
    with pytest.raises(ValueError, match=r"variant 'fast': \[parameters\] has no nonsense"):
        register("test_scene", "a scene", SCENES["sedov"].parameters, {}, {}, "1 s",
                 variants={"fast": {"doc": "", "parameters": {"nonsense": 1}}})
    assert "test_scene" not in SCENES


def test_the_command_lists_variants_and_refuses_one_with_restart(tmp_path, capsys):
    assert main(["scenes"]) == 0
    assert "variant 'long'" in capsys.readouterr().out
    assert main(["run", "--restart", str(tmp_path), "--variant", "long"]) == 2
    assert "--variant" in capsys.readouterr().err
    assert main(["run", "--variant", "lng", "-o", str(tmp_path / "out")]) == 2
    assert "did you mean 'long'" in capsys.readouterr().err and not (tmp_path / "out").exists()


def test_the_scene_reference_lists_every_variant():
    from diskjet import _reference as reference

    page = reference.scene_reference()
    for name, spec in SCENES.items():
        if not spec.variants:
            assert f"scene-{name}-variants" not in page
            continue
        label = f"(scene-{name}-variants)="
        start = page.index(label) + len(label)
        following = page.find(")=\n", start)
        text = page[start:following if following > 0 else None]
        for variant in spec.variants.values():
            assert f"| `{variant.name}` | {variant.doc} |" in text
            for key in list(variant.parameters) + [f"run.{k}" for k in variant.run]:
                assert f"`{key} = " in text, key
