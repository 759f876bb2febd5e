# Standardisation: (f - mean) / std with the train split's mean and (population) standard deviation,
# std floored at eps; clip: null (default, not clipped) or a bound, values clipped to [-clip, clip]
# (ur10fd.learn.normalisation.ZScoreScaler). With data.fresh_motions it is fitted on a deterministic
# draw of fresh motions (ur10fd.learn.data.fit_draw), not on the configured motion alone.
defaults:
  - zscore_schema
  - _self_
