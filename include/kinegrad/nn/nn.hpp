#pragma once
// The nn module: NHWC tensors, layers with hand-written backward passes,
// losses, Adam, weight files and the keypoint autoencoder. Independent of the
// kinematics and camera modules.

#include "kinegrad/nn/activations.hpp"
#include "kinegrad/nn/adam.hpp"
#include "kinegrad/nn/conv2d.hpp"
#include "kinegrad/nn/dense.hpp"
#include "kinegrad/nn/keypoint_autoencoder.hpp"
#include "kinegrad/nn/keypoint_ops.hpp"
#include "kinegrad/nn/losses.hpp"
#include "kinegrad/nn/parallel.hpp"
#include "kinegrad/nn/parameter.hpp"
#include "kinegrad/nn/tensor.hpp"
#include "kinegrad/nn/tensor_ops.hpp"
