#include "dany/narx_plant.hpp"

#include <cmath>
#include <utility>

namespace dany::zmp_plant {

NarxPlant::NarxPlant(NarxWeights weights) : w_(std::move(weights)) {
  input_gain_ = 2.0 / (w_.input_max - w_.input_min).array();
  output_gain_ = 2.0 / (w_.output_max - w_.output_min);
  a_.reserve(w_.sizes.size());
  for (int n : w_.sizes) a_.push_back(Eigen::VectorXd::Zero(n));
}

void NarxPlant::reset(double M_init, double zmp_init) {
  M1_ = M2_ = M_init;
  zmp_ = zmp_init;
}

double NarxPlant::step(double M) {
  const Eigen::Vector4d x(M, M1_, M2_, zmp_);
  a_[0] = ((x - w_.input_min).array() * input_gain_.array() - 1.0).matrix();
  for (size_t i = 0; i < w_.layers.size(); ++i) {
    const Layer& layer = w_.layers[i];
    Eigen::VectorXd& out = a_[i + 1];
    out.noalias() = layer.weights * a_[i];
    out += layer.biases;
    if (layer.activation == Activation::Tanh) {  // std::tanh (libm), not Eigen's vectorised approximation
      for (Eigen::Index j = 0; j < out.size(); ++j) out[j] = std::tanh(out[j]);
    }
  }
  M2_ = M1_;
  M1_ = M;
  zmp_ = (a_.back()[0] + 1.0) / output_gain_ + w_.output_min;
  return zmp_;
}

}  // namespace dany::zmp_plant
