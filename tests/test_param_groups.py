"""Parameter groups (dolfinx_cell/param_groups.py, dolfinx_cell/scene/parameters.py): the
mesh, time-stepping, contact and kinematics groups nested in every scene's Params, used
flat, each concept checked once where it lives. Pure Python: nothing is meshed or solved.
"""

from __future__ import annotations

import dataclasses

import pytest

from dolfinx_cell.cli_options import load_scene, scene_parser
from dolfinx_cell.fitting.model import free_parameters
from dolfinx_cell.param_groups import flat_dict, flat_fields, group, parameters
from dolfinx_cell.scene.parameters import (
    ContactParams,
    KinematicsParams,
    MeshParams,
    SteppingParams,
)
from dolfinx_cell.scenes import block, compression, contract, pipette, sphere, stretcher

#: every registered scene's module (a new one is checked too)
SCENES = {name: load_scene(name).module for name in contract.SCENES}

#: every scene's options before the groups (the flag names stay as they are)
OPTIONS = {
    "block": "E E0 E1 degree dt eta eta1 eta2 grade h height k kinematics l-step load model "
             "nu prony-terms rtol sigma0 t-end t-off width",
    "compression": "E E1 approach contact degree dt eta h h-surface kinematics model nu "
                   "penalty-factor radius rtol t-end t-ramp",
    "pipette": "E contact degree dp dp-initial drop-E drop-eta dt dt-min entry-radius eta h "
               "h-surface half-angle kinematics max-iterations model nu penalty-factor radius "
               "rtol strain-limit t-hold tau tension area-modulus formulation",
    "sphere": "G degree formulation h h-surface kinematics n nu order radius sigma0",
    "stretcher": "alpha cortex degree dt eta1-cortex eta1-cortex-final eta1-cyto "
                 "eta1-cyto-final eta2-cortex eta2-cyto h h-surface k-cortex k-cyto kinematics "
                 "n nu nucleus nucleus-material params profile quadrature-degree radius rtol "
                 "sigma0 t-end t-load tau1 tau2 vm-time xdmf-times",
}
GENERAL = {"--help", "--out", "--json", "--series", "--progress", "--verbose", "--tol",
           "--tol-mesh", "--no-space-error"}


def _options(scene: str) -> dict[str, object]:
    parser, _ = scene_parser(load_scene(scene))
    return {a.option_strings[-1]: a for a in parser._actions  # noqa: SLF001 (argparse's)
            if a.option_strings and a.option_strings[-1] not in GENERAL}


@pytest.mark.parametrize("scene", list(OPTIONS))
def test_the_flags_stay_as_they_are(scene):
    """The options of the five scenes are those of before the groups (the pipette's
    cortical tension, its area modulus and its formulation came after)."""
    assert sorted(o[2:] for o in _options(scene)) == sorted(OPTIONS[scene].split())


@pytest.mark.parametrize("scene", list(SCENES))
def test_one_option_per_flat_parameter(scene):
    """One option per flat parameter, each with its name (or the scene's FLAGS) and the
    scene's default; the groups are sections of --help."""
    options = _options(scene)
    params = SCENES[scene].Params()
    assert {a.dest: a.default for a in options.values()} == flat_dict(params)
    parser, _ = scene_parser(load_scene(scene))
    titles = {g.title for g in parser._action_groups}  # noqa: SLF001
    groups = {f.title for f in flat_fields(params) if f.title}
    assert groups <= titles and "mesh" in groups


def test_flat_construction_reading_and_replacing():
    """``Params(h=…, dt=…)`` builds the groups from the scene's defaults; ``p.h`` reads
    them; ``dataclasses.replace`` takes flat names (what fits do); a group instance can be
    given whole."""
    p = block.BlockParams(model="kv", h=0.25, dt=1.0, t_end=10.0)
    assert (p.h, p.degree, p.dt, p.mesh.order) == (0.25, 1, 1.0, 1)  # order: the block's 1
    q = dataclasses.replace(p, E=0.2, h=0.5, dt=2.0)
    assert (q.E, q.h, q.dt, q.t_end, q.mesh.degree) == (0.2, 0.5, 2.0, 10.0, 1)
    assert q.stepping == SteppingParams(dt=2.0) and p.stepping == SteppingParams(dt=1.0)
    whole = block.BlockParams(mesh=MeshParams(h=0.25, degree=2, order=1))
    assert (whole.h, whole.degree) == (0.25, 2)
    assert block.BlockParams(h=0.25) == block.BlockParams(mesh=MeshParams(h=0.25, degree=1,
                                                                          order=1))
    with pytest.raises(AttributeError):
        p.h = 0.1  # frozen: the flat name is read-only
    assert flat_dict(p)["h"] == 0.25 and "mesh" not in flat_dict(p)


def test_a_field_the_scene_does_not_offer_is_refused():
    """The block has no surface refinement: h_surface is no keyword of it, and a mesh group
    that changes it (or the cells' order the block fixes) is refused in one line."""
    with pytest.raises(TypeError, match="h_surface"):
        block.BlockParams(h_surface=0.1)
    with pytest.raises(ValueError, match=r"^order=2 has no effect in this scene \(its mesh "
                                         r"options are h, degree\)$"):
        block.BlockParams(mesh=MeshParams(h=0.5, degree=1, order=2))
    with pytest.raises(ValueError, match="mesh must be a MeshParams"):
        block.BlockParams(mesh=SteppingParams())


BAD_MESH = [(dict(h=0.0), "h=0.0"), (dict(h=1.5), "h=1.5"), (dict(h=-0.1), "h=-0.1"),
            (dict(h=0.2, h_surface=0.3), "h_surface=0.3"), (dict(degree=0), "degree=0"),
            (dict(degree=1.5), "degree=1.5"), (dict(h=float("nan")), "h=nan")]


@pytest.mark.parametrize("kw,fragment", BAD_MESH, ids=[str(k) for k, _ in BAD_MESH])
def test_the_mesh_checks_itself_once_for_every_scene(kw, fragment):
    """One group, one message: the same sizes are refused with the same line by the group
    and by every scene that offers them (before: five checks with four ranges)."""
    with pytest.raises(ValueError) as alone:
        MeshParams(**kw)
    assert fragment in str(alone.value)
    for mod in SCENES.values():
        offered = {f.name for f in flat_fields(mod.Params)}
        if set(kw) <= offered:
            with pytest.raises(ValueError) as err:
                mod.Params(**kw)
            assert str(err.value) == str(alone.value), mod.__name__


def test_the_stepping_contact_and_kinematics_groups():
    """Each group's own rules, the same for every scene that nests it."""
    with pytest.raises(ValueError, match=r"dt must lie in \(0, inf\).*got dt=0"):
        SteppingParams(dt=0)
    with pytest.raises(ValueError, match="rtol=0.01 has no effect with a fixed dt=1"):
        SteppingParams(dt=1.0, rtol=0.01)
    with pytest.raises(ValueError, match="grade=2 grades fixed steps"):
        SteppingParams(grade=2)
    with pytest.raises(ValueError,
                       match="penalty_factor=5.0 has no effect with contact='lagrange'"):
        ContactParams(penalty_factor=5.0)
    for beta in (0.5, 2e8):
        with pytest.raises(ValueError, match=r"penalty_factor must lie in \[1, 1e8\]"):
            ContactParams(contact="penalty", penalty_factor=beta)
    with pytest.raises(ValueError, match="penalty_factor must be finite"):
        ContactParams(contact="penalty", penalty_factor=float("nan"))
    with pytest.raises(ValueError, match="load=dead has no effect with kinematics='small-strain'"):
        KinematicsParams(load="dead")
    with pytest.raises(ValueError, match="strain_limit=0.2 has no effect with "
                                         "kinematics='finite-strain'"):
        KinematicsParams("finite-strain", strain_limit=0.2)
    for mod in (pipette, compression):
        with pytest.raises(ValueError, match="penalty_factor=5.0 has no effect"):
            mod.Params(penalty_factor=5.0)
        assert mod.Params(contact="penalty", penalty_factor=1.0).penalty_factor == 1.0
    assert block.BlockParams(kinematics="finite-strain", load="dead").kinematics_options.follower \
        is False


def test_what_spans_fields_stays_with_the_scene():
    """The scene keeps its cross-field rules: dt bounded by its load's duration, a contact
    scene's degree ≤ 2, the pipette's half-angle ≥ 0.1° (the cone itself admits (0, 45))."""
    with pytest.raises(ValueError, match=r"dt must lie in \(0, 2.5\] \(t_load\)"):
        stretcher.StretcherParams(dt=3.0)
    with pytest.raises(ValueError, match=r"dt must lie in \(0, 10\] \(t_end\)"):
        block.BlockParams(dt=20.0, t_end=10.0)
    for mod in (pipette, compression):
        with pytest.raises(ValueError, match="degree must be an integer in"):
            mod.Params(degree=3)
    assert sphere.SphereParams(degree=4).degree == 4
    assert pipette.PipetteParams(half_angle_deg=0.1).half_angle_deg == 0.1
    assert pipette.PipetteParams(half_angle_deg=44.99).half_angle_deg == 44.99
    for bad in (0.0999, 45.0, 0.0):
        with pytest.raises(ValueError, match="half_angle"):
            pipette.PipetteParams(half_angle_deg=bad)


def test_choices_are_checked_when_built():
    """A field declared with choices is checked by Params (before: by hand in each scene);
    a scene's narrower choices say why."""
    with pytest.raises(ValueError, match=r"^model must be one of \('sls', 'kv', '3pf', "
                                         r"'prony', 'burgers'\), got model='x'$"):
        block.BlockParams(model="x")
    with pytest.raises(ValueError, match="updated-mesh scheme needs a time-dependent scene"):
        sphere.SphereParams(kinematics="updated")
    assert block.BlockParams(kinematics="updated").kinematics == "updated"


def test_fits_see_the_flat_names():
    """A fit's free names are the flat ones (a group's included), and a bad one is listed
    against them."""
    p = block.BlockParams(model="kv", dt=2.0)
    (free,) = free_parameters(p, ["t_end"])
    assert free.name == "t_end" and free.start == 60.0
    with pytest.raises(ValueError, match=r"not a parameter of the scene; it has \[.*'dt'.*'h'"):
        free_parameters(p, ["mesh"])
    with pytest.raises(ValueError, match="not a real number"):
        free_parameters(p, ["degree"])


def test_a_group_declaration_is_checked():
    """Declaring a group with a field it does not have, or two parameters of one name, is
    a programming error found when the class is made."""
    with pytest.raises(TypeError, match="offers no field 'nope'"):
        group(MeshParams(), offer=("nope",))
    with pytest.raises(TypeError, match="two parameters are named 'h'"):
        @parameters
        class Twice:
            h: float = 0.1
            mesh: MeshParams = group(MeshParams(), offer=("h",))
    with pytest.raises(TypeError, match="is not one of"):
        group(KinematicsParams("updated"), choices={"kinematics": ("small-strain",)})
