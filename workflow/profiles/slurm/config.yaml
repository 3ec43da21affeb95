# Snakemake profile: run the DAG on a SLURM cluster through snakemake-executor-plugin-slurm (2.8).
#   snakemake --profile workflow/profiles/slurm [--configfile workflow/config/<scale>.yaml]
# Every key is a command-line option without its leading `--`; a flag given on the command line
# overrides the value here. Per-rule threads and resources (mem_mb, runtime, gpu) are declared in
# workflow/rules/*.smk; this file only supplies what a rule leaves out and how to talk to SLURM.

# Submit every job with sbatch; each job then runs `snakemake --executor slurm-jobstep` on its node.
executor: slurm

# At most this many jobs queued or running at once (a courtesy limit towards the cluster's queue).
jobs: 100

# Resources for a rule that declares none (the rules declare theirs). mem_mb -> sbatch --mem,
# runtime (minutes) -> sbatch -t. The cluster's default partition is used unless a rule or the
# command line sets `slurm_partition` (e.g. --default-resources slurm_partition=gpu); the account
# is guessed from your past jobs unless `slurm_account` is set the same way.
default-resources:
  mem_mb: 2000
  runtime: 60

# Poll job states with squeue instead of the plugin's default, sacct: sacct needs SLURM's accounting
# database, which small clusters (and CI's one-node cluster) lack, and without it the plugin waits
# forever. squeue only sees a finished job for MinJobAge seconds (300 by default in slurm.conf);
# the plugin falls back to sacct when MinJobAge is under 3x the first poll interval below.
slurm-status-command: squeue

# Seconds from submission to the first status poll (plugin default 40); later polls back off by 10 s
# each up to 180 s while no job finishes. 1 s keeps short jobs from idling; it costs one squeue call.
slurm-init-seconds-before-status-checks: 1

# Seconds to wait for an output file to appear on the shared file system after its job ended
# (network file systems show a file on the submitting host some time after the node wrote it).
latency-wait: 60

# Print each job's shell command, so a failed job's command can be copied from the log.
printshellcmds: true

# Jobs killed by SLURM (time limit, node failure) leave incomplete outputs: rerun them on restart.
rerun-incomplete: true
