#pragma once
// The umbrella header: kinegrad's core, which needs only Eigen (target
// kinegrad::kinegrad). Dual numbers, rotations and rigid transforms, the
// kinematic and geometry models, forward kinematics and Jacobians, the pinhole
// camera, the optimisers, the virtual-link schema and the keypoint controller,
// and the built-in robots.
//
// Not included, because they bring third-party libraries or are a layer of
// their own: the URDF loader (kinegrad/io/urdf.hpp, target kinegrad::urdf),
// the files (kinegrad/io/, target kinegrad::io), the neural networks
// (kinegrad/nn/nn.hpp) and the synthetic scene (kinegrad/scene/).

#include "kinegrad/errors.hpp"
#include "kinegrad/port.hpp"
#include "kinegrad/scalar.hpp"

#include "kinegrad/ad/derivatives.hpp"
#include "kinegrad/ad/dual.hpp"
#include "kinegrad/ad/numeric_diff.hpp"

#include "kinegrad/spatial/rigid_transform.hpp"
#include "kinegrad/spatial/rotation.hpp"

#include "kinegrad/kinematics/configuration.hpp"
#include "kinegrad/kinematics/data.hpp"
#include "kinegrad/kinematics/dual_jacobian.hpp"
#include "kinegrad/kinematics/forward_kinematics.hpp"
#include "kinegrad/kinematics/geometry_model.hpp"
#include "kinegrad/kinematics/jacobian.hpp"
#include "kinegrad/kinematics/model.hpp"
#include "kinegrad/kinematics/model_builder.hpp"

#include "kinegrad/camera/heatmap.hpp"
#include "kinegrad/camera/pinhole_camera.hpp"
#include "kinegrad/robots/iiwa14.hpp"

#include "kinegrad/optim/adam.hpp"
#include "kinegrad/optim/gradient_descent.hpp"
#include "kinegrad/optim/least_squares.hpp"

#include "kinegrad/schema/regression.hpp"
#include "kinegrad/schema/virtual_links.hpp"

#include "kinegrad/control/action_optimization.hpp"
