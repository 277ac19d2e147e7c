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
#define MGRS_PITCH_COEFFS_SHA256 "d3fe5d30fec1d20af27f418e4dc233d70731db897f8522080d91615cd784de34"

typedef struct { mgrs_real x[MGRS_PITCH_NX]; } mgrs_pitch_state;

static const mgrs_real mgrs_pitch_A_minus_I[MGRS_PITCH_NX][MGRS_PITCH_NX] = {
    {-5.843540518135626e-08, 0.00019520701383552363, -1.2467769769152975e-05, -6.204148979184618e-06, 1.0413183523731778e-05, 2.1942525992070245e-07, 5.254457368824498e-06, 0.0},
    {-0.00019520701383545216, -6.070872181851428e-06, 0.00014145458852986528, 8.386132763155924e-05, -0.00013302546735644352, -2.7092294074004737e-06, -6.511404033369384e-05, 0.0},
    {1.2467769780896686e-05, 0.00014145458852846528, -0.02088696808119228, -0.07491554624486585, 0.04208998521884945, 0.0005852292031910184, 0.014611938374447747, 0.0},
    {-6.2041489790095e-06, -8.386132762894915e-05, 0.07491554624486568, -0.011557382522690118, 0.022126121027195102, 0.0006527072195688467, 0.014957273532919922, 0.0},
    {1.0413183525007252e-05, 0.000133025467356783, -0.04208998521884752, 0.02212612102719393, -0.06518482910253098, -0.0035782674066149873, -0.07361272735358834, 0.0},
    {-2.1942525882683609e-07, -2.7092294091919416e-06, 0.0005852292031908829, -0.0006527072195681613, 0.003578267406615625, -0.0001483543792307751, -0.00465835195038167, 0.0},
    {-5.254457370253061e-06, -6.511404033803994e-05, 0.014611938374447462, -0.014957273532910502, 0.07361272735357603, -0.004658351950386102, -0.16506665207534854, 0.0},
    {-0.00029485962688017236, 0.003641627370610759, -0.044523271302885824, -0.024202763671596114, 0.039506180734363, 0.0008184796574456997, 0.019635505351229408, -1.0}
};
static const mgrs_real mgrs_pitch_B[MGRS_PITCH_NX][MGRS_PITCH_NY] = {
    {-0.00029485962687520796},
    {-0.0036416273706102943},
    {0.04452327130288586},
    {-0.024202763671596003},
    {0.03950618073436309},
    {-0.0008184796574457249},
    {-0.01963550535123031},
    {-7.158495348837885e-05}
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
