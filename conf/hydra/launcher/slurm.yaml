# @package hydra.launcher
# A sweep on a SLURM cluster through submitit (hydra-submitit-launcher): one SLURM array task per
# job, submitted from the login node; the sweep summary is written when every task has finished.
#   python -m ur10fd.train -m hydra/launcher=slurm hydra.launcher.partition=cpu freq=50,200,800 seed=0,1,2
# Resources are per job: cpus_per_task should equal trainer.threads (default 1); the memory
# covers an 800 Hz run (peak RSS measured by `python -m ur10fd.bench`, see docs/performance.md).
defaults:
  - submitit_slurm
partition: ${oc.env:UR10FD_SLURM_PARTITION,cpu}  # sbatch --partition
account: ${oc.env:UR10FD_SLURM_ACCOUNT,null}     # sbatch --account (null: your default)
timeout_min: 60          # sbatch --time, minutes per job (the seed protocol at 800 Hz takes a few)
cpus_per_task: 1         # sbatch --cpus-per-task: keep = trainer.threads
mem_gb: 2                # sbatch --mem, GB per job
tasks_per_node: 1
nodes: 1
gpus_per_node: null      # CPU only
array_parallelism: 64    # at most this many jobs of the sweep running at once
max_num_timeout: 0       # no automatic resubmission (resume=... continues a run by hand)
setup: null              # shell lines run before the job, e.g. ["source ~/venvs/ur10fd/bin/activate"]
