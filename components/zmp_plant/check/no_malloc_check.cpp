// Checks that NarxPlant::step allocates nothing: the core's sources are compiled into this program
// with EIGEN_RUNTIME_NO_MALLOC (and assertions on), so an Eigen heap allocation while they are
// forbidden aborts. Run by tests/test_zmp_plant.py: no_malloc_check <weights file>.
#include "dany/narx_plant.hpp"

#include <cstdio>
#include <utility>

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: %s <weights file>\n", argv[0]);
    return 2;
  }
  dany::zmp_plant::NarxWeights weights;
  try {
    weights = dany::zmp_plant::load_weights(argv[1]);
  } catch (const dany::zmp_plant::WeightsError& e) {
    std::fprintf(stderr, "%s\n", e.what());
    return 1;
  }
  dany::zmp_plant::NarxPlant plant(std::move(weights));
  plant.reset(0.01, -0.002);
  double sum = 0;
  Eigen::internal::set_is_malloc_allowed(false);
  for (int k = 0; k < 1000; ++k) sum += plant.step(0.2 * ((k % 40) - 20) / 20.0);
  Eigen::internal::set_is_malloc_allowed(true);
  std::printf("1000 steps without allocation (sum of zmp %.6g m)\n", sum);
  return 0;
}
