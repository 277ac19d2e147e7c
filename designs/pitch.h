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
#define MGRS_PITCH_INPUTS_SHA256 "a4de76f0f34759acc5bdea5f33832f42e0f2a0adf1f9891f27fc05a4d1df30ad"
#define MGRS_PITCH_COEFFS_SHA256 "9b511cea4eaf5418aa4e25f18866646ebc40538ecd456e4a9af71ac247af7f3e"

typedef struct { mgrs_real x[MGRS_PITCH_NX]; } mgrs_pitch_state;

static const mgrs_real mgrs_pitch_A_minus_I[MGRS_PITCH_NX][MGRS_PITCH_NX] = {
    {-5.948748860173936e-08, -0.0001952101039852318, -1.2820096190769785e-05, -6.3653597905119265e-06, 1.068916615029892e-05, 2.2561576542463932e-07, -5.396948117171067e-06, 0.0},
    {0.00019521010398482704, -6.239913205141612e-06, -0.00014518140259607085, -8.629332449310522e-05, 0.0001367413962046652, 2.7869510410971614e-06, -6.69171121405394e-05, 0.0},
    {1.2820096190787778e-05, -0.00014518140259560858, -0.020882379856642652, -0.07490824272504473, 0.04208112265125925, 0.0005858239521798078, -0.014611172096864362, 0.0},
    {-6.365359789764189e-06, 8.62933244928308e-05, 0.07490824272504548, -0.011558829512336444, 0.022125092941117797, 0.0006534566781511802, -0.01496003188571517, 0.0},
    {1.0689166150510373e-05, -0.00013674139620492982, -0.04208112265125833, 0.02212509294111602, -0.06516280468273938, -0.0035807134041886918, 0.07360310294513348, 0.0},
    {-2.2561576502979443e-07, 2.786951041065462e-06, 0.0005858239521797045, -0.0006534566781532618, 0.0035807134041886185, -0.00014871959608986351, 0.004664087033339972, 0.0},
    {5.396948116546475e-06, -6.691711213600903e-05, -0.014611172096863414, 0.01496003188571626, -0.0736031029451266, 0.00466408703334922, -0.1650234601590933, 0.0},
    {-0.00029473411440698573, -0.00364201301559648, -0.04451309870531247, -0.024202725254609647, 0.039496488107963336, 0.0008192642292600243, -0.01963434330649592, -1.0}
};
static const mgrs_real mgrs_pitch_B[MGRS_PITCH_NX][MGRS_PITCH_NY] = {
    {-0.00029473411440373594},
    {0.0036420130155963796},
    {0.044513098705312636},
    {-0.024202725254609543},
    {0.039496488107963426},
    {-0.0008192642292600552},
    {0.019634343306496275},
    {-7.152881754673404e-05}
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
