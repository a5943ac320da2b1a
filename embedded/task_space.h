/* Task-space control of the seed's arm (rp3): see task_space.c and docs/embedded.md. */
#ifndef TASK_SPACE_H
#define TASK_SPACE_H

#include "rp3.h"

#define TASK_SPACE_K ((rp3_real)1600)           /* N/m: the spring pulling the tip */
#define TASK_SPACE_D ((rp3_real)120)            /* N m s/rad on the angles, N s/m on the extensions */
#define TASK_SPACE_DT ((rp3_real)0.0009765625)  /* s: the control period, 2^-10 (about 1 kHz) */

int task_space_tick(const rp3_params *p, const rp3_real target[3], const rp3_real theta[rp3_NDOF],
                    const rp3_real dtheta[rp3_NDOF], rp3_real u[rp3_NDOF], rp3_real error[3]);
int task_space_run(const rp3_params *p, const rp3_real target[3], unsigned steps,
                   rp3_real theta[rp3_NDOF], rp3_real dtheta[rp3_NDOF], rp3_real error[3]);

#endif
