// Drag on one sphere of diameter d in liquid (density rho_f, viscosity mu) [docs/models.md "Drag"]:
//   F = 3 pi mu d f(Re) (u - v),   Re = rho_f |u - v| d / mu,
//   Stokes:           f = 1
//   Schiller-Naumann: f = 1 + 0.15 Re^0.687 (Re < 1000),  f = 0.44 Re / 24 above  (C_D = 24 f / Re)
//   [Schiller & Naumann, Z. Ver. Dtsch. Ing. 77 (1933) 318; Clift, Grace & Weber 1978]
// Di Felice voidage correction, with the superficial Reynolds number Re_s = eps Re:
//   F = 3 pi mu d f(Re_s) eps^(1 - chi) (u - v),   chi = 3.7 - 0.65 exp(-(1.5 - log10 Re_s)^2 / 2)
//   [Di Felice, Int. J. Multiphase Flow 20 (1994) 153]: F = C_D(Re_s) rho pi d^2/8 (eps |u - v|)^2
//   eps^-chi written with the interstitial velocity; eps -> 1 gives the single-sphere law.
#include <math.h>

#include "magsep/fluid.h"

static inline double drag_f(ms_drag_law law, double re)
{
    if (law == MS_DRAG_STOKES || !(re > 0)) return 1.0;
    if (re < 1000.0) return 1.0 + 0.15 * pow(re, 0.687);
    return 0.44 * re / 24.0;
}

/// The drag coefficient beta of F = beta (u - v), kg/s.
double cp_drag_beta(ms_drag_law law, ms_voidage_model vm, double rho_f, double mu, double d, double eps, double wrel)
{
    double re = rho_f * wrel * d / mu;
    double base = 3.0 * M_PI * mu * d;
    if (vm == MS_VOIDAGE_DI_FELICE) {
        double res = eps * re;
        double chi = 3.7;
        if (res > 0) {
            double q = 1.5 - log10(res);
            chi = 3.7 - 0.65 * exp(-0.5 * q * q);
        }
        return base * drag_f(law, res) * pow(eps, 1.0 - chi);
    }
    return base * drag_f(law, re);
}

void ms_fluid_drag_force(ms_drag_law law, ms_voidage_model vm, double rho_f, double mu, double d, double eps, const double u[3],
                         const double v[3], double F[3])
{
    double w[3] = {u[0] - v[0], u[1] - v[1], u[2] - v[2]};
    double wr = sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2]);
    double b = cp_drag_beta(law, vm, rho_f, mu, d, eps, wr);
    for (int k = 0; k < 3; k++) F[k] = b * w[k];
}
