# decision=cusum: Page's CUSUM per joint on the per-sample log-likelihood ratios of "joint j
# faulty" against "no fault" (a model's calibrated posteriors, the training prior divided out;
# a baseline's exactly). An alarm when a joint's statistic reaches the threshold, which is fitted
# for the operator's false_alarms_per_hour on healthy_hours of simulated healthy motion of the
# model's own scenario (with the scenario keys given), at the stream's rate; or threshold= nats.
# summary.json `change`: the threshold, its fit, every alarm (joint, time, estimated onset).
# Fields: ur10fd.config.monitor.DecisionConfig; the stage: ur10fd.online.change.
name: cusum
