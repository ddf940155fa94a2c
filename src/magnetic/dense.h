/// @file dense.h
/// The dense linear solve shared by the multipole references (two_sphere.c, multipole.c): one
/// work area (matrix, right-hand side, solution, pivots, a table of ln j!) and one LU solve,
/// LAPACK dgesv where the build found LAPACK (Debian: OpenBLAS), GSL's LU otherwise.
/// Internal to the exact-reference library.
#ifndef MS_MAGNETIC_DENSE_H
#define MS_MAGNETIC_DENSE_H

#include "magsep/base.h"

#include <stddef.h>

typedef struct ms_dense {
    size_t n;     ///< unknowns
    double* M;    ///< n x n matrix; address entries with MS_DENSE_AT (layout of the solver)
    double* rhs;  ///< right-hand side (n)
    double* x;    ///< solution (n), filled by ms_dense_solve
    double* lnf;  ///< lnf[j] = ln j!, j < n_lnf
    size_t n_lnf;
    void* piv;    ///< pivots (n size_t: room for either solver's kind)
} ms_dense;

#ifdef MS_HAVE_LAPACK
#define MS_DENSE_AT(D, r, c) ((D)->M[(size_t)(c) * (D)->n + (size_t)(r)]) // column-major (LAPACK)
#else
#define MS_DENSE_AT(D, r, c) ((D)->M[(size_t)(r) * (D)->n + (size_t)(c)]) // row-major (GSL)
#endif

/// Allocate a zeroed n x n system and fill the ln j! table for j < n_lnf. who names the caller
/// in the error message. @return MS_OK or MS_ERR_NOMEM (nothing left allocated).
ms_status ms_dense_alloc(ms_dense* d, size_t n, size_t n_lnf, const char* who);

/// Release what ms_dense_alloc took (safe on a zeroed or partly filled struct).
void ms_dense_free(ms_dense* d);

/// Solve M x = rhs (M and rhs are overwritten). who and what (the problem's parameters) go into
/// the error message. @return MS_OK, MS_ERR_NAN for a singular system, MS_ERR_INTERNAL.
ms_status ms_dense_solve(ms_dense* d, const char* who, const char* what);

/// Solve M X = B for nrhs right-hand sides at once; B is n x nrhs, column c at B + c n, and is
/// overwritten by X (M overwritten). @return as ms_dense_solve.
ms_status ms_dense_solve_many(ms_dense* d, double* B, size_t nrhs, const char* who, const char* what);

#endif
