/* pitch.h: discrete pitch controller of mgrs-design. Generated from pitch.json (controller.discrete);
 * do not edit: regenerate with `make designs`; `mgrs-design check` verifies it.
 *
 *   y (inputs,  MGRS_PITCH_NY): theta [rad]
 *   u (outputs, MGRS_PITCH_NU): M_x [N m]
 *   convention: u = K y (the sign is inside K); N = F_l(P, K), lower LFT.
 *   Tustin at dt = 0.2 s, 1 sample(s) of output delay, balanced realization;
 *   step: u = C x + D y, then x <- A x + B y (call once per sample, y measured at
 *   this sample; with the delay the u returned was computed from earlier samples).
 *   A is stored as A - I and the update computed as x + ((A - I) x + B y), the same
 *   recursion with better precision in float for poles near z = 1.
 * C99, no dynamic memory; mgrs_real is double unless compiled with -DMGRS_REAL=float.
 */
#ifndef MGRS_PITCH_H
#define MGRS_PITCH_H

#ifndef MGRS_REAL
#define MGRS_REAL double
#endif
#ifndef MGRS_REAL_TYPEDEF
#define MGRS_REAL_TYPEDEF
typedef MGRS_REAL mgrs_real;
#endif

#define MGRS_PITCH_NX 8
#define MGRS_PITCH_NY 1
#define MGRS_PITCH_NU 1
#define MGRS_PITCH_DT 0.2
#define MGRS_PITCH_DELAY_SAMPLES 1
#define MGRS_PITCH_INPUTS_SHA256 "b2bff918d22847789adc027fe066afbbd03e74e93fcba7065401fd5ff0cacc08"
#define MGRS_PITCH_COEFFS_SHA256 "9f5df5e21c06f193aac0316de0a80e808c95e74d4fdb7058721a5c95ccc7b24b"

typedef struct { mgrs_real x[MGRS_PITCH_NX]; } mgrs_pitch_state;

static const mgrs_real mgrs_pitch_A_minus_I[MGRS_PITCH_NX][MGRS_PITCH_NX] = {
    {-5.84353664345727e-08, 0.00019520701371325615, -1.2467756993286729e-05, -6.2041431146873096e-06, 1.0413173476806325e-05, 2.1942504935926205e-07, 5.2544522005321015e-06, 0.0},
    {-0.0001952070137128289, -6.070866275909026e-06, 0.0001414544577974594, 8.386124268316817e-05, -0.0001330253371931511, -2.7092268845186768e-06, -6.511397726005653e-05, 0.0},
    {1.2467757004994914e-05, 0.00014145445779666202, -0.020886968201450418, -0.07491554643410507, 0.0420899854551338, 0.00058522922578175, 0.014611938393163973, 0.0},
    {-6.204143113735629e-06, -8.386124268370892e-05, 0.07491554643410586, -0.011557382481331535, 0.022126121050988604, 0.0006527072372201003, 0.014957273456050656, 0.0},
    {1.0413173476592837e-05, 0.0001330253371939492, -0.04208998545513415, 0.022126121050985974, -0.06518482968259698, -0.0035782675101027326, -0.07361272759612823, 0.0},
    {-2.1942504990978354e-07, -2.709226884601535e-06, 0.0005852292257822256, -0.0006527072372180216, 0.0035782675101016783, -0.00014835439394300654, -0.004658352217769108, 0.0},
    {-5.254452195052536e-06, -6.511397725912815e-05, 0.014611938393162454, -0.014957273456051523, 0.07361272759611318, -0.004658352217773334, -0.16506665317862224, 0.0},
    {-0.00029485962094345764, 0.0036416273581210954, -0.04452327157260305, -0.02420276367017158, 0.039506180993731155, 0.0008184796873390757, 0.01963550538119433, -1.0}
};
static const mgrs_real mgrs_pitch_B[MGRS_PITCH_NX][MGRS_PITCH_NY] = {
    {-0.0002948596209381986},
    {-0.0036416273581207645},
    {0.044523271572603176},
    {-0.024202763670171563},
    {0.03950618099373113},
    {-0.0008184796873392226},
    {-0.019635505381195132},
    {-7.158495496693754e-05}
};
static const mgrs_real mgrs_pitch_C[MGRS_PITCH_NU][MGRS_PITCH_NX] = {
    {0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0}
};
static const mgrs_real mgrs_pitch_D[MGRS_PITCH_NU][MGRS_PITCH_NY] = {
    {0.0}
};

static inline void mgrs_pitch_reset(mgrs_pitch_state *s)
{
    int i;
    for (i = 0; i < MGRS_PITCH_NX; ++i) s->x[i] = (mgrs_real)0;
}

static inline void mgrs_pitch_step(mgrs_pitch_state *s, const mgrs_real y[MGRS_PITCH_NY], mgrs_real u[MGRS_PITCH_NU])
{
    mgrs_real xn[MGRS_PITCH_NX];
    int i, j;
    for (i = 0; i < MGRS_PITCH_NU; ++i) {
        mgrs_real acc = (mgrs_real)0;
        for (j = 0; j < MGRS_PITCH_NX; ++j) acc += mgrs_pitch_C[i][j] * s->x[j];
        for (j = 0; j < MGRS_PITCH_NY; ++j) acc += mgrs_pitch_D[i][j] * y[j];
        u[i] = acc;
    }
    for (i = 0; i < MGRS_PITCH_NX; ++i) {
        mgrs_real acc = (mgrs_real)0;
        for (j = 0; j < MGRS_PITCH_NX; ++j) acc += mgrs_pitch_A_minus_I[i][j] * s->x[j];
        for (j = 0; j < MGRS_PITCH_NY; ++j) acc += mgrs_pitch_B[i][j] * y[j];
        xn[i] = s->x[i] + acc;
    }
    for (i = 0; i < MGRS_PITCH_NX; ++i) s->x[i] = xn[i];
}

#endif /* MGRS_PITCH_H */
