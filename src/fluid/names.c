// Name tables of the enums of include/magsep/fluid.h, generated from their X-macro lists (base.h
// MS_ENUM_NAMES_DEFINE): the case parser and the outputs use the same strings.
#include "magsep/fluid.h"

MS_ENUM_NAMES_DEFINE(ms_fluid_solver, ms_fluid_solver, MS_FLUID_SOLVER_LIST)
MS_ENUM_NAMES_DEFINE(ms_flow_type, ms_flow_type, MS_FLOW_TYPE_LIST)
MS_ENUM_NAMES_DEFINE(ms_fluid_bc_type, ms_fluid_bc_type, MS_FLUID_BC_TYPE_LIST) // periodic: "?"
MS_ENUM_NAMES_DEFINE(ms_inlet_profile, ms_inlet_profile, MS_INLET_PROFILE_LIST)
MS_ENUM_NAMES_DEFINE(ms_drag_law, ms_drag_law, MS_DRAG_LAW_LIST)
MS_ENUM_NAMES_DEFINE(ms_voidage_model, ms_voidage_model, MS_VOIDAGE_MODEL_LIST)
MS_ENUM_NAMES_DEFINE(ms_drag_scheme, ms_drag_scheme, MS_DRAG_SCHEME_LIST)
MS_ENUM_NAMES_DEFINE(ms_turbulence_model, ms_turbulence_model, MS_TURBULENCE_MODEL_LIST)
MS_ENUM_NAMES_DEFINE(ms_ibm_method, ms_ibm_method, MS_IBM_METHOD_LIST)
