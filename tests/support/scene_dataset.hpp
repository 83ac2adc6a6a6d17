// A small data set of the built-in iiwa scene holding the T, collected with the
// paper's protocol: the perception tests train and run the CLI on it.
#pragma once

#include <cstdint>

#include "kinegrad/data/dataset.hpp"
#include "kinegrad/scene/data_collection.hpp"
#include "kinegrad/scene/default_scene.hpp"

namespace kgtest {

/// `sequences` sequences of 10 frames of size×size images, seeded.
inline kinegrad::Dataset smallSceneDataset(int size, int sequences, std::uint64_t seed) {
  const kinegrad::scene::Scene sc = kinegrad::scene::defaultIiwaScene(size, kinegrad::scene::makeTObject());
  kinegrad::scene::CollectionOptions co;
  co.num_sequences = sequences;
  co.frames_per_sequence = 10;
  co.seed = seed;
  return kinegrad::scene::collectDataset(sc, co);
}

}  // namespace kgtest
