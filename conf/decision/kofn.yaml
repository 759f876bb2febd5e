# decision=kofn (the default): the study's rule. A class is decided when its smoothed score
# (kofn: the share of the last n samples whose argmax it is; ema; none) reaches enter, and a
# fault decision is released below exit. Its false-alarm rate is not set in advance: decision=cusum
# sets one. Fields: ur10fd.config.monitor.DecisionConfig (smoothing, alpha, n, enter, exit).
name: kofn
