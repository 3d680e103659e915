/* axyb — umbrella header of the core solver library. */
#ifndef AXYB_AXYB_H
#define AXYB_AXYB_H

#include "axyb/status.h"
#include "axyb/transform.h"
#include "axyb/solve.h"
#include "axyb/fk.h"
#include "axyb/version.h"
#include "axyb/kinematics.h"
#include "axyb/timesync.h"
#include "axyb/plan.h"
#include "axyb/drift.h"

#endif
