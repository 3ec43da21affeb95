# Snakemake profile: run the DAG on this machine (the default scale needs 2 CPU cores).
#   snakemake --profile workflow/profiles/local [--configfile workflow/config/<scale>.yaml]
# Every key is a command-line option without its leading `--`; a flag on the command line wins.

# Cores to use in total; a rule's `threads` is capped to this.
cores: 2

# Print each job's shell command, so a failed job's command can be copied from the log.
printshellcmds: true

# A job interrupted mid-way (Ctrl-C, power loss) leaves incomplete outputs: rerun it on restart.
rerun-incomplete: true
