# Defaults for `deadline bundle submit` (the other parameters are given with -p on submission; see
# README.md, "Farms").
parameterValues:
- name: FilesPerTask
  value: 4
- name: Subcommand
  value: analyze
