// Dense LU solve of the multipole references (dense.h). LAPACK's dgesv (column-major) is many
// times faster than GSL's LU with Debian's OpenBLAS, which matters for chains at contact
// (thousands of unknowns); GSL's LU (row-major) is the fallback. The pivots are checked here:
// gsl_linalg_LU_solve would call GSL's aborting error handler on a zero pivot.
#include "magnetic/dense.h"

#include <gsl/gsl_linalg.h>
#include <gsl/gsl_sf_gamma.h>
#include <math.h>
#include <string.h>

#ifdef MS_HAVE_LAPACK
extern void dgesv_(const int* n, const int* nrhs, double* a, const int* lda, int* ipiv, double* b, const int* ldb,
                   int* info);
#endif

ms_status ms_dense_alloc(ms_dense* d, size_t n, size_t n_lnf, const char* who)
{
    memset(d, 0, sizeof *d);
    d->n = n;
    d->n_lnf = n_lnf;
    d->M = ms_alloc(n * n * sizeof(double));
    d->rhs = ms_alloc(n * sizeof(double));
    d->x = ms_alloc(n * sizeof(double));
    d->piv = ms_alloc(n * sizeof(size_t));
    d->lnf = ms_alloc(n_lnf * sizeof(double));
    if (!d->M || !d->rhs || !d->x || !d->piv || !d->lnf) {
        ms_dense_free(d);
        return ms_error(MS_ERR_NOMEM, "%s: no memory for %zu unknowns", who, n);
    }
    memset(d->M, 0, n * n * sizeof(double));
    memset(d->rhs, 0, n * sizeof(double));
    // lnf[j] = ln j!; exact to rounding of gsl_sf_lngamma.
    for (size_t j = 0; j < n_lnf; j++) d->lnf[j] = gsl_sf_lngamma((double)j + 1.0);
    return MS_OK;
}

void ms_dense_free(ms_dense* d)
{
    const size_t n = d->n;
    ms_free(d->lnf, d->n_lnf * sizeof(double));
    ms_free(d->piv, n * sizeof(size_t));
    ms_free(d->x, n * sizeof(double));
    ms_free(d->rhs, n * sizeof(double));
    ms_free(d->M, n * n * sizeof(double));
    memset(d, 0, sizeof *d);
}

ms_status ms_dense_solve_many(ms_dense* d, double* B, size_t nrhs, const char* who, const char* what)
{
    const size_t n = d->n;
#ifdef MS_HAVE_LAPACK
    if (n > (size_t)2147483647 || nrhs > (size_t)2147483647)
        return ms_error(MS_ERR_RANGE, "%s: %zu unknowns exceed LAPACK's int (%s)", who, n, what);
    const int nn = (int)n, nr = (int)nrhs;
    int info = 0;
    dgesv_(&nn, &nr, d->M, &nn, (int*)d->piv, B, &nn, &info);
    if (info != 0)
        return ms_error(info > 0 ? MS_ERR_NAN : MS_ERR_INTERNAL, "%s: %s system (%s)", who,
                        info > 0 ? "singular" : "invalid", what);
#else
    gsl_matrix_view Mv = gsl_matrix_view_array(d->M, n, n);
    gsl_permutation perm = {n, (size_t*)d->piv};
    int signum = 0;
    if (gsl_linalg_LU_decomp(&Mv.matrix, &perm, &signum) != 0)
        return ms_error(MS_ERR_INTERNAL, "%s: LU decomposition failed (%s)", who, what);
    for (size_t k = 0; k < n; k++)
        if (!(fabs(d->M[k * n + k]) > 0.0)) return ms_error(MS_ERR_NAN, "%s: singular system (%s)", who, what);
    for (size_t c = 0; c < nrhs; c++) {
        gsl_vector_view bv = gsl_vector_view_array(B + c * n, n);
        if (gsl_linalg_LU_svx(&Mv.matrix, &perm, &bv.vector) != 0)
            return ms_error(MS_ERR_INTERNAL, "%s: LU solve failed (%s)", who, what);
    }
#endif
    return MS_OK;
}

ms_status ms_dense_solve(ms_dense* d, const char* who, const char* what)
{
    // one right-hand side: solved in place in rhs (as LAPACK does), then copied to x
    MS_TRY(ms_dense_solve_many(d, d->rhs, 1, who, what));
    memcpy(d->x, d->rhs, d->n * sizeof(double));
    return MS_OK;
}
