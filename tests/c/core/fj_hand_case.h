/**
 * fj_hand_case.h: the controller's hand-computed case (docs/controller.md), shared by
 * test_controller.c and test_controller_robust.c: c = (2, 3, 4, 5, 6), u_N = 100, unit gains,
 * FLS off, and the measured state hand_x.
 */
#ifndef FJ_HAND_CASE_H
#define FJ_HAND_CASE_H

#include "fj_controller.h"

static void hand_params(fj_controller_params_t *p)
{
    fj_controller_params_default(p);
    p->c1 = 2.0F;
    p->c2 = 3.0F;
    p->c3 = 4.0F;
    p->c4 = 5.0F;
    p->c5 = 6.0F;
    p->u_N = 100.0F;
    p->fls = false;
}

static const float hand_x[5] = {0.6F, 0.1F, 0.2F, -0.3F, 0.05F};

#endif /* FJ_HAND_CASE_H */
