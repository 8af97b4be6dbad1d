// Every friction model of the core, and their list: what the Python bindings instantiate
// (cpp/src/bound_types.hpp). A new model is a header following friction/concept.hpp, included
// here and added to FrictionModels.
#pragma once

#include "nlhinf/friction/concept.hpp"
#include "nlhinf/friction/dahl.hpp"
#include "nlhinf/friction/lugre.hpp"
#include "nlhinf/friction/sigmoid.hpp"

namespace nlhinf {

// A list of friction model templates on the joint count.
template <template <int> class... F>
struct FrictionList {};

using FrictionModels = FrictionList<DahlFriction, LuGreFriction, SigmoidFriction>;

}  // namespace nlhinf
