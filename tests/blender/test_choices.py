"""Every front end offers the identifiers the library accepts, and starts from the library's defaults
(``operations/identifiers.py``): the sidebar's enum items, the operators' and scene settings'
properties, the command line's choices and defaults, and the options dataclasses."""

import argparse

import bpy
import pytest

import rotation_doctor
from rotation_doctor.cli import batch
from rotation_doctor.operations import analysis, conversion, identifiers, rebake, simplify, visualbake
from rotation_doctor.settings import choices


@pytest.fixture
def registered(empty_scene):
    rotation_doctor.register()
    yield
    rotation_doctor.unregister()


def identifiers_of(items):
    return tuple(item[0] for item in items)


def cli_option(command, dest):
    """The argparse action of `command`'s option that stores into `dest`."""
    commands = next(a for a in batch.build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    return next(a for a in commands.choices[command]._actions if a.dest == dest)


def operator_property(idname, name):
    return getattr(bpy.ops.rotation_doctor, idname).get_rna_type().properties[name]


def scene_setting(name):
    return type(bpy.context.scene.rotation_doctor).bl_rna.properties[name]


ENUMS = [  # (library identifiers, the sidebar's items, CLI command and dest, operator, property, scene setting)
    (identifiers.METHODS, choices.METHOD_ITEMS, "convert", "method", "convert_rotation_mode", "method",
     "convert_method"),
    (identifiers.INTERPOLATIONS, choices.INTERPOLATION_ITEMS, "rebake", "interpolation", "rebake",
     "interpolation", "rebake_interpolation"),
    (identifiers.TIMINGS, choices.TIMING_ITEMS, "rebake", "timing", "rebake", "timing", "rebake_timing"),
    (identifiers.SCOPES, choices.SCOPE_ITEMS, None, None, "analyze", "scope", "analysis_scope"),
    (identifiers.FRAME_RANGES, choices.FRAME_RANGE_ITEMS, None, None, "rebake", "range_mode", None),
    (identifiers.CONVENTIONS, choices.CONVENTION_ITEMS, "translate", "source", "copy_rotation_as", "convention",
     "clipboard_convention"),
    (identifiers.TOLERANCE_UNITS, choices.TOLERANCE_UNIT_ITEMS, None, None, "simplify", "tolerance_unit", None),
]


@pytest.mark.parametrize("accepted, items, command, dest, operator, prop, setting", ENUMS,
                         ids=[enum[3] for enum in ENUMS])
def test_the_sidebar_the_operators_and_the_cli_offer_what_the_library_accepts(
        registered, accepted, items, command, dest, operator, prop, setting):
    assert identifiers_of(items) == accepted  # in the library's order
    if command is not None:
        assert tuple(cli_option(command, dest).choices) == accepted
    for rna in (operator_property(operator, prop), *([scene_setting(setting)] if setting else [])):
        assert tuple(item.identifier for item in rna.enum_items) == accepted


def test_the_euler_orders_and_modes_offered_are_rotmaths(registered):
    from rotation_doctor import rotmath

    assert identifiers_of(choices.ROTATION_MODE_ITEMS) == rotmath.ROTATION_MODES
    assert identifiers_of(choices.EULER_ORDER_ITEMS) == rotmath.EULER_ORDERS
    assert tuple(cli_option("convert", "target_mode").choices) == rotmath.ROTATION_MODES
    assert tuple(cli_option("analyze", "order").choices) == rotmath.EULER_ORDERS


def test_the_cli_offers_the_bvh_rotate_modes_of_the_importer():
    option = cli_option("analyze", "bvh_rotate_mode")
    assert tuple(option.choices) == identifiers.BVH_ROTATE_MODES
    assert option.default == identifiers.DEFAULT_BVH_ROTATE_MODE
    importer = bpy.ops.import_anim.bvh.get_rna_type().properties["rotate_mode"]
    assert set(identifiers.BVH_ROTATE_MODES) <= {item.identifier for item in importer.enum_items}


DEFAULTS = [  # (library default, options dataclass field, CLI command and dest, operator and property, scene setting)
    (identifiers.DEFAULT_METHOD, conversion.ConversionOptions("XYZ").method, "convert", "method",
     "convert_rotation_mode", "method", "convert_method"),
    (identifiers.DEFAULT_TOLERANCE_DEG, conversion.ConversionOptions("XYZ").tolerance_deg, "convert", "tolerance",
     "convert_rotation_mode", "tolerance", "convert_tolerance"),
    (identifiers.DEFAULT_STEP, conversion.ConversionOptions("XYZ").step, "convert", "step",
     "convert_rotation_mode", "step", "convert_step"),
    (identifiers.DEFAULT_INTERPOLATION, rebake.RebakeOptions().interpolation, None, None,
     "rebake", "interpolation", "rebake_interpolation"),  # the command line asks for it (required)
    (identifiers.DEFAULT_TIMING, rebake.RebakeOptions().timing, "rebake", "timing", "rebake", "timing",
     "rebake_timing"),
    (identifiers.DEFAULT_STEP, rebake.RebakeOptions().step, "rebake", "step", "rebake", "step", "rebake_step"),
    (identifiers.DEFAULT_TOLERANCE_DEG, rebake.RebakeOptions().tolerance_deg, "rebake", "tolerance",
     "rebake", "tolerance", "rebake_tolerance"),
    (identifiers.DEFAULT_TOLERANCE_DEG, simplify.SimplifyOptions().tolerance_deg, "simplify", "tolerance",
     "simplify", "tolerance", None),
    (identifiers.DEFAULT_TOLERANCE_DEG, visualbake.BakeOptions().tolerance_deg, "bake", "tolerance",
     "bake_visual", "tolerance", None),
    (identifiers.DEFAULT_THRESHOLD_DEG, analysis.AnalysisOptions().threshold_deg, "analyze", "threshold",
     "analyze", "threshold", "analysis_threshold"),
    (identifiers.DEFAULT_GIMBAL_ORDER, analysis.AnalysisOptions().gimbal_order, "analyze", "order",
     "analyze", "gimbal_order", "analysis_gimbal_order"),
    (identifiers.DEFAULT_FRAME_RANGE, identifiers.DEFAULT_FRAME_RANGE, None, None, "rebake", "range_mode", None),
    (identifiers.DEFAULT_CONVENTION, identifiers.DEFAULT_CONVENTION, None, None, "copy_rotation_as", "convention",
     "clipboard_convention"),
]


@pytest.mark.parametrize("default, in_options, command, dest, operator, prop, setting", DEFAULTS,
                         ids=[f"{d[4]}.{d[5]}" for d in DEFAULTS])
def test_every_front_end_starts_from_the_librarys_default(
        registered, default, in_options, command, dest, operator, prop, setting):
    assert in_options == default
    if command is not None:
        assert cli_option(command, dest).default == default
    assert same(operator_property(operator, prop).default, default)
    if setting is not None:
        assert same(getattr(bpy.context.scene.rotation_doctor, setting), default)


def same(stored, default):
    """Blender keeps a float property in single precision."""
    return stored == pytest.approx(default, rel=1e-6) if isinstance(default, float) else stored == default


@pytest.mark.parametrize("setting", ["analysis_scope", "fix_scope", "convert_scope", "rebake_scope"])
def test_every_panel_starts_from_the_librarys_scope(registered, setting):
    # (the operators called without a panel keep Blender's convention, the selection)
    assert getattr(bpy.context.scene.rotation_doctor, setting) == identifiers.DEFAULT_SCOPE
