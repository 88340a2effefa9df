"""Identification of the NN ZMP plant from recorded data (docs/identification.md).

`data`: reading a `dany run` result CSV into a uniformly sampled (M, zmp) series, the NARX
regressors, MATLAB's mapminmax scaling and the train / validation / test split. `arx`: the linear
ARX baseline and the NRMSE. numpy only: the network trainers come later, in their own modules."""
