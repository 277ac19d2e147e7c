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
#define MGRS_PITCH_COEFFS_SHA256 "ff2fc0ff6854adbd66d0e3a1ed0156de0b83c22445c155da710fb7a611fb2e65"

typedef struct { mgrs_real x[MGRS_PITCH_NX]; } mgrs_pitch_state;

static const mgrs_real mgrs_pitch_A_minus_I[MGRS_PITCH_NX][MGRS_PITCH_NX] = {
    {-5.948751380380202e-08, 0.00019521010410806242, -1.2820106047337821e-05, -6.3653642024545065e-06, 1.0689173798063828e-05, 2.256159787500237e-07, 5.396952053713573e-06, 0.0},
    {-0.00019521010410798666, -6.239918490136276e-06, 0.00014518151955814394, 8.629340048318581e-05, -0.00013674151303140955, -2.786953981421341e-06, -6.691716844106841e-05, 0.0},
    {1.2820106046664306e-05, 0.00014518151955860578, -0.020882379845513, -0.0749082427161983, 0.042081122619071695, 0.0005858240848474363, 0.014611172089430913, 0.0},
    {-6.365364202494625e-06, -8.629340048379715e-05, 0.07490824271619868, -0.011558829526303493, 0.02212509294846053, 0.0006534568093448116, 0.014960031895697959, 0.0},
    {1.0689173799056138e-05, 0.00013674151303139263, -0.04208112261907386, 0.02212509294846319, -0.06516280462256419, -0.0035807139908942314, -0.07360310289644, 0.0},
    {-2.2561597851972038e-07, -2.786953980936127e-06, 0.0005858240848477684, -0.0006534568093443249, 0.00358071399089317, -0.00014871968029295246, -0.004664088477455514, 0.0},
    {-5.396952053235426e-06, -6.691716843971282e-05, 0.014611172089430146, -0.014960031895691964, 0.07360310289645211, -0.004664088477440028, -0.16502345999283263, 0.0},
    {-0.00029473408295597315, 0.003642013035351461, -0.04451309867987318, -0.024202725266571575, 0.0394964880773264, 0.0008192644045525732, 0.019634343295837256, -1.0}
};
static const mgrs_real mgrs_pitch_B[MGRS_PITCH_NX][MGRS_PITCH_NY] = {
    {-0.00029473408295292724},
    {-0.003642013035351309},
    {0.0445130986798733},
    {-0.024202725266571516},
    {0.03949648807732619},
    {-0.0008192644045525014},
    {-0.019634343295836926},
    {-7.152881742425555e-05}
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
