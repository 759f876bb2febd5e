# @package hydra.launcher
# Local parallel jobs (hydra-joblib-launcher: one loky worker process per job).
#   python -m ur10fd.train -m hydra/launcher=joblib freq=50,200,800 fault_deg=0.1,0.5,1
# Cores: every job runs torch on `trainer.threads` intra-op threads (default 1, applied by
# ur10fd.jobs.training.train with torch.set_num_threads), so keep n_jobs x trainer.threads <= cores:
# 2 jobs x 1 thread on a 2-core machine; on 16 cores e.g. hydra.launcher.n_jobs=8 trainer.threads=2.
# (loky also caps each worker's OpenMP/BLAS pools at cores // n_jobs.)
_target_: hydra_plugins.hydra_joblib_launcher.joblib_launcher.JoblibLauncher
n_jobs: 2
backend: null
prefer: processes
require: null
verbose: 0
timeout: null
pre_dispatch: 2*n_jobs
batch_size: auto
temp_folder: null
max_nbytes: null
mmap_mode: r
