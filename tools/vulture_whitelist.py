"""What vulture (at 60% confidence) takes for unused but Blender or Python uses, where vulture cannot see it.

Read by vulture with the rest of the tree (``vulture . --min-confidence 60 --exclude "*/.venv*,tests"``, as
tests/core/test_dead_code.py runs it): a name is used once it is read here. Only names that something
outside our code reads belong here, each under the reason; a name of ours that nothing reads is removed
(or wired to where it was meant to go), never listed. Not shipped, never imported by the add-on.
"""


class _Reads:
    """Stands for the object whose attribute Blender or Python reads (an expression here, never run for it)."""

    def __getattr__(self, name):
        return self


_ = _Reads()

# Blender calls these by name: an operator's modal handler and cancel, a UIList's drawing and filtering.
_.modal, _.cancel, _.draw_item, _.draw_filter, _.filter_items
# Blender reads these class attributes: a panel's tooltip.
_.bl_description
# Python reads a module's __getattr__ and __dir__ (PEP 562: animio's lazy bpy modules).
_.__getattr__, _.__dir__
# Blender's own properties, set for what Blender draws or evaluates (layouts, editors, preferences,
# constraints, the benchmarks' and tools' scenes).
_.use_property_split, _.use_property_decorate, _.alignment, _.show_region_ui, _.show_region_channels
_.show_splash, _.use_preferences_save, _.show_tooltips, _.max_y, _.use_limit_y, _.owner_space, _.target_space
_.subtarget, _.select_control_point, _.rotation_quaternion
# argparse reads a subparsers action's ``required``.
_.required
# The scene settings and preferences, read by name: the panels draw them with ``layout.prop(settings,
# "name")``, the results by ``shown_results.result_attribute``, the scene settings follow a preference by
# its name (``properties._follows_preference``), the findings list's active row by ``template_list``.
_.default_threshold, _.default_tolerance, _.findings_index
_.convert_target_mode, _.convert_tolerance, _.convert_step, _.convert_scope, _.convert_all_takes, _.fix_scope
_.rebake_interpolation, _.rebake_timing, _.rebake_tolerance, _.rebake_step, _.rebake_scope, _.rebake_all_takes
_.result_convert, _.result_fix_quaternion_flips, _.result_euler_filter, _.result_rebake, _.result_simplify
_.result_bake_visual, _.result_clean_up, _.result_smooth
