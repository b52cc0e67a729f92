// A stand-in for Flamenco Manager's job compiler, written from Flamenco's documentation
// (https://flamenco.blender.org/usage/job-types/ and the built-in job compiler scripts): a job type
// script is plain JavaScript defining JOB_TYPE and compileJob(job); it sees a global `author`, with
// author.Task(name, type) (a task: addCommand(command), addDependency(task)) and
// author.Command(name, parameters), and `job.settings`, `job.addTask(task)`. The Manager fills in
// the defaults of JOB_TYPE.settings and refuses a job without a required setting.
//
// Usage: node flamenco_stand_in.js JOB_TYPE_SCRIPT SETTINGS_JSON
// Prints the compiled job as JSON: {"settings": {...}, "tasks": [{name, type, commands, dependencies}]}.
"use strict";

const fs = require("fs");
const vm = require("vm");

function standIn(scriptPath, given) {
    const tasks = [];
    const author = {
        Task(name, type) {
            if (typeof name !== "string" || typeof type !== "string") {
                throw new Error(`author.Task(name, type) takes two strings, got ${name}, ${type}`);
            }
            const task = { name, type, commands: [], dependencies: [] };
            return {
                record: task,
                addCommand(command) { task.commands.push(command); },
                addDependency(other) {
                    if (!other || !other.record) throw new Error("addDependency takes a task made by author.Task");
                    task.dependencies.push(other.record.name);
                },
            };
        },
        Command(name, parameters) {
            if (name === "exec" && (typeof parameters.exe !== "string" || !Array.isArray(parameters.args)
                                    || !parameters.args.every((arg) => typeof arg === "string"))) {
                throw new Error("an exec command takes exe (a string) and args (an array of strings)");
            }
            return { name, parameters };
        },
    };
    const context = vm.createContext({ author, print: console.log, alert: console.log });
    vm.runInContext(fs.readFileSync(scriptPath, "utf-8"), context, { filename: scriptPath });
    const jobType = vm.runInContext("JOB_TYPE", context);
    const settings = {};
    for (const setting of jobType.settings) {
        if (setting.key in given) settings[setting.key] = given[setting.key];
        else if ("default" in setting) settings[setting.key] = setting.default;
        else if (setting.required) throw new Error(`the job has no ${setting.key}, a required setting`);
        if (setting.choices && setting.key in settings && !setting.choices.includes(settings[setting.key])) {
            throw new Error(`${setting.key}: ${settings[setting.key]} is not one of its choices`);
        }
    }
    const unknown = Object.keys(given).filter((key) => !jobType.settings.some((s) => s.key === key));
    if (unknown.length) throw new Error(`settings the job type does not have: ${unknown.join(", ")}`);
    const job = { settings, addTask(task) { tasks.push(task.record); } };
    vm.runInContext("compileJob", context)(job);
    return { label: jobType.label, settings, tasks };
}

try {
    console.log(JSON.stringify(standIn(process.argv[2], JSON.parse(process.argv[3]))));
} catch (error) {
    console.error(`error: ${error.message || error}`);
    process.exit(2);
}
