// SPDX-License-Identifier: GPL-3.0-or-later
//
// Rotation Doctor over a folder of .blend files, as a Flamenco job type: copy this file into the
// `scripts` folder next to flamenco-manager. Each task runs one subcommand over `files_per_task`
// files (in name order) and writes its part, reports_dir/part-KKKKK.json, whole or not at all; the
// last task, after all of them, merges the parts into merged_report and names the parts of tasks
// that never finished. A file that cannot be read is an error entry of its part (the task still
// succeeds, so the Manager does not retry good work); a task run again writes the same bytes.
// See README.md, "Farms".

const SUBCOMMANDS = ["analyze", "convert", "fix", "rebake", "simplify", "bake", "cleanup", "smooth"];

const JOB_TYPE = {
    label: "Rotation Doctor",
    description: "Analyse or clean up the rotations of a folder of .blend files, in chunks, then merge the reports",
    settings: [
        { key: "blender_executable", type: "string", subtype: "file_path", default: "{blender}",
          description: "Blender with the Rotation Doctor extension enabled, or a Python with the bpy module" },
        { key: "launch_args", type: "string", default: "-b -c rotation_doctor",
          description: "What starts the command line after the executable: '-b -c rotation_doctor' for Blender, '-m rotation_doctor' for Python" },
        { key: "shots_dir", type: "string", subtype: "dir_path", required: true,
          description: "The folder of .blend files" },
        { key: "reports_dir", type: "string", subtype: "dir_path", required: true,
          description: "Where each task writes its part (and an editing subcommand its edited files, in edited/)" },
        { key: "merged_report", type: "string", subtype: "file_path", required: true,
          description: "The merged JSON report (outside reports_dir)" },
        { key: "file_count", type: "int32", required: true, description: "How many .blend files shots_dir holds" },
        { key: "files_per_task", type: "int32", default: 4, description: "Files per task" },
        { key: "subcommand", type: "string", choices: SUBCOMMANDS, default: "analyze" },
        { key: "extra_args", type: "string", default: "",
          description: "More arguments for the subcommand, such as '--to QUATERNION' for convert" },
    ],
};

function compileJob(job) {
    const settings = job.settings;
    const fileCount = settings.file_count;
    const perTask = settings.files_per_task;
    if (!(fileCount >= 1) || !(perTask >= 1)) {
        throw `file_count and files_per_task must be at least 1, got ${fileCount} and ${perTask}`;
    }
    if (!SUBCOMMANDS.includes(settings.subcommand)) {
        throw `subcommand must be one of ${SUBCOMMANDS.join(", ")}, got ${settings.subcommand}`;
    }
    const launch = settings.launch_args.split(" ").filter((word) => word.length > 0);

    const chunks = [];
    for (let first = 1; first <= fileCount; first += perTask) {
        const last = Math.min(first + perTask - 1, fileCount);
        const task = author.Task(`${settings.subcommand}-files-${first}-${last}`, "blender");
        task.addCommand(author.Command("exec", {
            exe: settings.blender_executable,
            args: launch.concat(["task", settings.subcommand, settings.shots_dir, settings.reports_dir,
                                 "--first", String(first), "--per-task", String(perTask),
                                 "--extra", settings.extra_args]),
        }));
        job.addTask(task);
        chunks.push(task);
    }

    const merge = author.Task("merge", "misc");
    merge.addCommand(author.Command("exec", {
        exe: settings.blender_executable,
        args: launch.concat(["merge", settings.reports_dir, "--expect", `${fileCount}/${perTask}`, "--keep-going",
                             "--json", settings.merged_report]),
    }));
    for (const chunk of chunks) {
        merge.addDependency(chunk);
    }
    job.addTask(merge);
}
