/* atdrive: physical automatic-transmission driveline simulation. Umbrella header: includes
 * every public header. Conventions (SI units, signs, state order): docs/model.md. */
#ifndef ATDRIVE_ATDRIVE_H
#define ATDRIVE_ATDRIVE_H

#include "atdrive/version.h"
#include "atdrive/status.h"
#include "atdrive/context.h"
#include "atdrive/params.h"
#include "atdrive/converter.h"
#include "atdrive/converter_table.h"
#include "atdrive/engine.h"
#include "atdrive/driveline_components.h"
#include "atdrive/driver.h"
#include "atdrive/profile.h"
#include "atdrive/model.h"
#include "atdrive/solver.h"
#include "atdrive/scenario.h"
#include "atdrive/cycle.h"
#include "atdrive/backward.h"
#include "atdrive/assembly.h"
#include "atdrive/batch.h"
#include "atdrive/io.h"

#endif
