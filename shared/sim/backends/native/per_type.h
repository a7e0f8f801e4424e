/* Include the kernel body named by BODY once for each element type of the second-order
 * moments: PTYPE _Float16 with suffix SFX f16 (mixed16 storage), float with f32. Used as
 *     #define BODY "lbm_body.h"
 *     #include "per_type.h"
 * (no include guard: each use instantiates another body). */
#define PTYPE _Float16
#define SFX f16
#include BODY
#undef PTYPE
#undef SFX

#define PTYPE float
#define SFX f32
#include BODY
#undef PTYPE
#undef SFX
#undef BODY
