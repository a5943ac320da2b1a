/* sin and cos of x in float without libm: x = k pi/2 + r, |r| <= pi/4, by three-part
 * Cody-Waite (k * PIO2_1 is exact for |k| < 2^16, so |x| < 1e4 rad), then the Cephes
 * sinf/cosf polynomials on [-pi/4, pi/4] (about 1 ulp), and the quadrant k mod 4. */
#include "fw_sincos.h"

#define TWO_OVER_PI 0.636619772F
#define PIO2_1 1.5703125F                   /* pi/2 = PIO2_1 + PIO2_2 + PIO2_3 */
#define PIO2_2 4.837512969970703125e-4F
#define PIO2_3 7.54978995489188216e-8F

void fw_sincosf(float x, float *s, float *c)
{
    const float kf = x * TWO_OVER_PI;
    const int k = (int)(kf >= 0.0F ? kf + 0.5F : kf - 0.5F);
    const float fk = (float)k;
    const float r = ((x - fk * PIO2_1) - fk * PIO2_2) - fk * PIO2_3;
    const float z = r * r;
    const float sr = ((-1.9515295891e-4F * z + 8.3321608736e-3F) * z - 1.6666654611e-1F) * z * r + r;
    const float cr = ((2.443315711809948e-5F * z - 1.388731625493765e-3F) * z + 4.166664568298827e-2F)
                     * z * z - 0.5F * z + 1.0F;
    switch (k & 3) {
    case 0: *s = sr; *c = cr; break;
    case 1: *s = cr; *c = -sr; break;
    case 2: *s = -sr; *c = -cr; break;
    default: *s = -cr; *c = sr; break;
    }
}
