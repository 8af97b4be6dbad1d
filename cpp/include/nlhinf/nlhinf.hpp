// nlhinf C++ core: include this one header to use the whole core without Python.
#pragma once

#include "nlhinf/batch.hpp"
#include "nlhinf/closed_loop.hpp"
#include "nlhinf/dahl_friction.hpp"
#include "nlhinf/divergence.hpp"
#include "nlhinf/plant.hpp"
#include "nlhinf/regulator.hpp"
#include "nlhinf/rk4.hpp"
#include "nlhinf/two_link_arm.hpp"
#include "nlhinf/types.hpp"
