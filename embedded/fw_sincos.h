/* A sine/cosine of the firmware's own, for the generated code's P_SINCOS hook:
 *   -Drp3_SINCOS(x,s,c)='fw_sincosf((x), &(s), &(c))' -include fw_sincos.h */
#ifndef FW_SINCOS_H
#define FW_SINCOS_H

void fw_sincosf(float x, float *s, float *c);

#endif
