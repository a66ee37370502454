/* One translation unit of a generated model and the integrators.
 *
 * gearsym builds each model's library from this file: the model (model.c,
 * copied here as model_source.h) first, then the integrators (integrate.c, as
 * integrate_source.h) with their calls to the model made directly to its
 * static functions instead of through its table, so that the compiler can
 * inline the field into the step loop; with GS_LW defined, the model also
 * has its field and rates for GS_LW lanes at once in structure-of-arrays form
 * (gs_field_lanes, gs_rates_lanes), which the lockstep glide of gs_rk4_lanes
 * calls. The library exports what model.c and
 * integrate.c export on their own: the model table and gs_rk4, gs_dp45,
 * gs_layout. Compiling model.c and integrate.c separately gives the same
 * results, through the table.
 */
#if defined(__GNUC__) || defined(__clang__)
#define GS_HOT_FN static inline __attribute__((always_inline))
#endif
#define GS_LW 8   /* the lanes of gs_rk4_lanes's lockstep glide, and of the model's lane functions (gs_field_lanes) */
#include "model_source.h"

#define GS_EXCITE(m, t, p, ex) ((void)(m), gs_excite(t, p, ex))
#define GS_FIELD(m, t, y, p, ex, side, dy, J) ((void)(m), gs_field(t, y, p, ex, side, dy, J))
#define GS_SWITCHING(m, t, y, p, ex, h) ((void)(m), gs_switching(t, y, p, ex, h))
#define GS_SWITCHING_JAC(m, t, y, p, ex, dhdy, dhdt) ((void)(m), gs_switching_jac(t, y, p, ex, dhdy, dhdt))
#define GS_RATES(m, t, y, p, ex, f, h, r) ((void)(m), gs_rates(t, y, p, ex, f, h, r))

#include "integrate_source.h"
