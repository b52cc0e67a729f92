# Rotation Doctor over a folder of .blend files, as an Open Job Description job (AWS Deadline Cloud's
# job format; runs locally with `openjd run`). Each task runs one subcommand over FilesPerTask files
# (in name order) and writes its part, ReportsDir/part-KKKKK.json, whole or not at all; the last step
# merges the parts into MergedReport and names the parts of tasks that never finished. See README.md,
# "Farms". A file that cannot be read is an error entry of its part (the task still succeeds, so the
# farm does not retry good work); a task killed and run again writes the same bytes.
#
# The tasks run bash (Linux and macOS workers). Every value reaches the command line through an
# environment variable, never through the shell's parsing.
specificationVersion: jobtemplate-2023-09
name: "Rotation Doctor {{Param.Subcommand}}"
description: Runs Rotation Doctor over the .blend files of a folder in chunks, then merges the reports.
parameterDefinitions:
- name: BlenderExecutable
  type: PATH
  objectType: FILE
  dataFlow: IN
  description: Blender (with the Rotation Doctor extension enabled), or a Python with the bpy module.
  default: blender
- name: LaunchArgs
  type: STRING
  description: >-
    What starts Rotation Doctor's command line after BlenderExecutable, words separated by spaces:
    "-b -c rotation_doctor" for Blender, "-m rotation_doctor" for a Python with bpy.
  default: -b -c rotation_doctor
- name: ShotsDir
  type: PATH
  objectType: DIRECTORY
  dataFlow: IN
  description: The folder of .blend files.
- name: ReportsDir
  type: PATH
  objectType: DIRECTORY
  dataFlow: OUT
  description: Where each task writes its part (and an editing subcommand its edited files, in edited/).
- name: MergedReport
  type: PATH
  objectType: FILE
  dataFlow: OUT
  description: The merged JSON report (outside ReportsDir).
- name: FilesPerTask
  type: INT
  minValue: 1
  default: 4
- name: FileCount
  type: INT
  minValue: 1
  description: How many .blend files the submitter found in ShotsDir (the task ranges are fixed at submission).
- name: Subcommand
  type: STRING
  allowedValues: [analyze, convert, fix, rebake, simplify, bake, cleanup, smooth]
  default: analyze
- name: ExtraArgs
  type: STRING
  description: More arguments for the subcommand, such as "--to QUATERNION" for convert.
  default: ""
jobEnvironments:
- name: RotationDoctorSettings
  variables:
    RD_BLENDER: "{{Param.BlenderExecutable}}"
    RD_LAUNCH: "{{Param.LaunchArgs}}"
    RD_SHOTS: "{{Param.ShotsDir}}"
    RD_REPORTS: "{{Param.ReportsDir}}"
    RD_MERGED: "{{Param.MergedReport}}"
    RD_PER_TASK: "{{Param.FilesPerTask}}"
    RD_FILE_COUNT: "{{Param.FileCount}}"
    RD_SUBCOMMAND: "{{Param.Subcommand}}"
    RD_EXTRA: "{{Param.ExtraArgs}}"
steps:
- name: Chunks
  parameterSpace:
    taskParameterDefinitions:
    - name: FirstFile
      type: INT
      # 1, 1 + FilesPerTask, ...: each task's first file, counted from 1 in name order
      range: "1-{{Param.FileCount}}:{{Param.FilesPerTask}}"
  script:
    actions:
      onRun:
        command: bash
        args: ["{{Task.File.Run}}", "{{Task.Param.FirstFile}}"]
    embeddedFiles:
    - name: Run
      type: TEXT
      data: |
        set -eu
        read -r -a launch <<< "$RD_LAUNCH"
        exec "$RD_BLENDER" "${launch[@]}" task "$RD_SUBCOMMAND" "$RD_SHOTS" "$RD_REPORTS" \
            --first "$1" --per-task "$RD_PER_TASK" --extra "$RD_EXTRA"
- name: Merge
  dependencies:
  - dependsOn: Chunks
  script:
    actions:
      onRun:
        command: bash
        args: ["{{Task.File.Run}}"]
    embeddedFiles:
    - name: Run
      type: TEXT
      data: |
        set -eu
        read -r -a launch <<< "$RD_LAUNCH"
        exec "$RD_BLENDER" "${launch[@]}" merge "$RD_REPORTS" --expect "$RD_FILE_COUNT/$RD_PER_TASK" \
            --keep-going --json "$RD_MERGED"
