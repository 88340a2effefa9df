// The NN ZMP plant: the NARX network of thesis section 4.3.2 in parallel (closed-loop)
// simulation. One sample k computes
//   zmp(k) = net(M(k), M(k-1), M(k-2), zmp(k-1))
// with its own previous output fed back, then shifts the delay line. The network scales its
// inputs and unscales its output with MATLAB's mapminmax to [-1, 1] (docs/zmp_plant.md):
//   x_s = (x - min) * gain - 1,   gain = 2 / (max - min);   y = (y_s + 1) / gain_out + min_out.
// step() is allocation-free: the layer buffers are sized once, in the constructor.
#pragma once

#include "dany/narx_weights.hpp"

#include <Eigen/Core>

#include <vector>

namespace dany::zmp_plant {

class NarxPlant {
 public:
  explicit NarxPlant(NarxWeights weights);

  // Start: M(k-1) = M(k-2) = M_init [rad], zmp(k-1) = zmp_init [m]; output() is zmp_init.
  void reset(double M_init, double zmp_init);
  // One sample with the input M(k) [rad]: returns zmp(k) [m] and makes it output().
  double step(double M);

  double output() const { return zmp_; }
  const NarxWeights& weights() const { return w_; }

 private:
  NarxWeights w_;
  Eigen::Vector4d input_gain_;
  double output_gain_ = 1;
  std::vector<Eigen::VectorXd> a_;  // a_[0]: scaled regressors; a_[i]: outputs of layer i
  double M1_ = 0, M2_ = 0, zmp_ = 0;  // M(k-1), M(k-2), zmp(k-1) before a step; zmp(k) after
};

}  // namespace dany::zmp_plant
