"""``hydra/launcher=batched``: ur10fd's Hydra launcher that trains a sweep's small models as batched
groups (:mod:`ur10fd.jobs.batched_training`)."""
