#pragma once
// The nn module: NHWC tensors, layers with hand-written backward passes,
// losses, Adam, weight files and the keypoint autoencoder. Independent of the
// kinematics module; from below it uses only kinegrad/random.hpp (Rng),
// camera/gaussian_kernel.hpp (the one Gaussian-map kernel) and
// optim/adam_rule.hpp (Adam's constants, shared with optim::adam).

#include "kinegrad/nn/activations.hpp"
#include "kinegrad/nn/adam.hpp"
#include "kinegrad/nn/conv2d.hpp"
#include "kinegrad/nn/direct_conv.hpp"
#include "kinegrad/nn/dense.hpp"
#include "kinegrad/nn/keypoint_autoencoder.hpp"
#include "kinegrad/nn/keypoint_autoencoder_options.hpp"
#include "kinegrad/nn/keypoint_networks.hpp"
#include "kinegrad/nn/keypoint_ops.hpp"
#include "kinegrad/nn/losses.hpp"
#include "kinegrad/nn/parallel.hpp"
#include "kinegrad/nn/parameter.hpp"
#include "kinegrad/nn/tensor.hpp"
#include "kinegrad/nn/tensor_ops.hpp"
