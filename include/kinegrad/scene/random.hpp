#pragma once
// Transition shim: scene's generator is kinegrad::Rng (kinegrad/random.hpp).
#include "kinegrad/random.hpp"

namespace kinegrad {
namespace scene {
using kinegrad::Rng;
}  // namespace scene
}  // namespace kinegrad
