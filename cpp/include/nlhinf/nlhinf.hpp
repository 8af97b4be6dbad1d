// nlhinf C++ core: include this one header to use the whole core without Python.
#pragma once

#include "nlhinf/arm/two_link.hpp"
#include "nlhinf/check.hpp"
#include "nlhinf/control/any_controller.hpp"
#include "nlhinf/control/controller.hpp"
#include "nlhinf/control/filtered_derivative.hpp"
#include "nlhinf/control/friction_observer.hpp"
#include "nlhinf/control/hinf_regulator.hpp"
#include "nlhinf/control/pd_gravity.hpp"
#include "nlhinf/control/pid.hpp"
#include "nlhinf/friction/models.hpp"
#include "nlhinf/plant.hpp"
#include "nlhinf/sim/batch.hpp"
#include "nlhinf/sim/divergence.hpp"
#include "nlhinf/sim/rk4.hpp"
#include "nlhinf/sim/simulate.hpp"
#include "nlhinf/types.hpp"
