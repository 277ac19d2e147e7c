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
#define MGRS_PITCH_COEFFS_SHA256 "5ea3b0fd2419771d8ea33772dcfc95531b4e073d3a1af72fc44a9069971bf376"

typedef struct { mgrs_real x[MGRS_PITCH_NX]; } mgrs_pitch_state;

static const mgrs_real mgrs_pitch_A_minus_I[MGRS_PITCH_NX][MGRS_PITCH_NX] = {
    {-5.843522032922266e-08, 0.00019520701334034324, -1.246771251020615e-05, -6.204122594030131e-06, 1.0413138400327321e-05, 2.194243877202198e-07, 5.254434136086991e-06, 0.0},
    {-0.00019520701334002006, -6.070846590544576e-06, 0.00014145402243154296, 8.386095942373641e-05, -0.00013302490373336105, -2.709219282231317e-06, -6.51137669294728e-05, 0.0},
    {1.2467712523130762e-05, 0.0001414540224310282, -0.020886968695869035, -0.0749155472200315, 0.04208998641713937, 0.000585229487597502, 0.014611938463127415, 0.0},
    {-6.204122594052849e-06, -8.38609594229263e-05, 0.07491554722003291, -0.011557382321004006, 0.022126121158087937, 0.0006527074761835343, 0.014957273141231754, 0.0},
    {1.0413138400759713e-05, 0.00013302490373422253, -0.04208998641714203, 0.022126121158088707, -0.06518483206142334, -0.0035782686835362293, -0.07361272855929356, 0.0},
    {-2.1942438653672049e-07, -2.7092192826388993e-06, 0.0005852294875976374, -0.0006527074761854749, 0.0035782686835352405, -0.00014835456149198123, -0.004658355157037505, 0.0},
    {-5.2544341388166516e-06, -6.511376692867567e-05, 0.014611938463127716, -0.014957273141228121, 0.07361272855930136, -0.004658355157038961, -0.16506665762861805, 0.0},
    {-0.00029485955609185395, 0.0036416273263166947, -0.04452327268193907, -0.024202763676149232, 0.039506182054761446, 0.0008184800335044191, 0.0196355054951335, -1.0}
};
static const mgrs_real mgrs_pitch_B[MGRS_PITCH_NX][MGRS_PITCH_NY] = {
    {-0.0002948595560899288},
    {-0.00364162732631645},
    {0.04452327268193933},
    {-0.024202763676149274},
    {0.03950618205476128},
    {-0.0008184800335044245},
    {-0.01963550549513322},
    {-7.158496106295965e-05}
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
