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

#define MGRS_PITCH_NX 9
#define MGRS_PITCH_NY 1
#define MGRS_PITCH_NU 1
#define MGRS_PITCH_DT 0.2
#define MGRS_PITCH_DELAY_SAMPLES 1
#define MGRS_PITCH_INPUTS_SHA256 "de7ea29a7ef1373176dc0b3db371724b5d48c23f826f5c9a0a544b0a0299f20f"
#define MGRS_PITCH_COEFFS_SHA256 "5c1624600ee420fad140438f1ee2274db25aa91618808f3b8188c3f77aebf295"

typedef struct { mgrs_real x[MGRS_PITCH_NX]; } mgrs_pitch_state;

static const mgrs_real mgrs_pitch_A_minus_I[MGRS_PITCH_NX][MGRS_PITCH_NX] = {
    {-5.843540507033396e-08, 0.0001952070138363887, -1.246776971676661e-05, -6.2041489472216976e-06, 1.041318347479983e-05, -2.194252569590234e-07, 5.2544573381860155e-06, 6.124753563779202e-10, 0.0},
    {-0.00019520701383760606, -6.0708721549840305e-06, 0.00014145458789822826, 8.386132722170956e-05, -0.00013302546672863447, 2.7092293916657986e-06, -6.511404003593096e-05, -4.7204489451828794e-11, 0.0},
    {1.2467769747750062e-05, 0.0001414545878948785, -0.020886968081211932, -0.07491554624483622, 0.04208998521887563, -0.0005852292020317463, 0.014611938374674113, -7.896993453130365e-08, 0.0},
    {-6.204148966265055e-06, -8.386132722037832e-05, 0.07491554624483436, -0.011557382522630721, 0.02212612102711935, -0.0006527072184514525, 0.014957273533071627, -7.299600257695473e-08, 0.0},
    {1.0413183502069537e-05, 0.00013302546672638665, -0.042089985218875685, 0.022126121027121574, -0.06518482910248447, 0.0035782674018057527, -0.07361272735456707, 3.214323144717221e-07, 0.0},
    {2.1942525804236896e-07, 2.709229391629779e-06, -0.0005852292020314471, 0.0006527072184517081, -0.00357826740180635, -0.00014835437847082744, 0.004658351937239667, -3.76681630978903e-08, 0.0},
    {-5.254457357581787e-06, -6.511404003443639e-05, 0.01461193837466998, -0.01495727353306925, 0.07361272735455353, 0.004658351937234048, -0.16506665208025761, 1.8188587900921168e-06, 0.0},
    {3.3969155679618686e-10, -5.427211038849255e-10, 7.769571287405225e-08, -7.232329173418646e-08, 3.182122249577601e-07, 3.613388139515504e-08, -1.8201974395025405e-06, -1.1639240691665533, 0.0},
    {-0.0002948596267473123, 0.0036416273704842485, -0.04452327130291028, -0.024202763671523367, 0.039506180734359735, -0.0008184796559280491, 0.01963550535151789, -1.0069710148021935e-07, -1.0}
};
static const mgrs_real mgrs_pitch_B[MGRS_PITCH_NX][MGRS_PITCH_NY] = {
    {-0.00029485962754399617},
    {-0.0036416273704188797},
    {0.044523271302910145},
    {-0.024202763671523842},
    {0.03950618073435964},
    {0.0008184796559279864},
    {-0.01963550535151876},
    {-1.0086776435039914e-07},
    {-7.158495347576648e-05}
};
static const mgrs_real mgrs_pitch_C[MGRS_PITCH_NU][MGRS_PITCH_NX] = {
    {0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0}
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
