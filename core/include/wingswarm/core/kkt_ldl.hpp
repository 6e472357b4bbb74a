#pragma once
// A sparse symmetric indefinite LDL' factorization for the KKT systems of our trajectory NLP,
// behind MA27's calling sequence so that Ipopt 3.11 can use it (linear_solver "ma27"; Debian's
// libipopt has no HSL, but its loader accepts MA27 entry points through LSL_setMA27).
//
// Why: MUMPS and the reference BLAS under it took about half of a swarm simulation's CPU
// (docs/performance.md), most of it overhead on a matrix of about 450 rows. The KKT matrix of a
// transcription is a chain of stages: ordered by breadth-first levels (from a pseudo-peripheral
// node, with the few dense rows such as the free time step h set aside as a border), it is block
// tridiagonal. Factorizing it is a frontal sweep along the levels: each front holds the current
// level, the next level and the border; the current level's variables are eliminated with 1x1
// pivots under MA27's threshold test (|d| >= u times the largest entry of its column, u =
// CNTL(1)); a variable that fails it is delayed into the next front. The last front (the border
// and whatever was delayed) takes what fails the test by Bunch and Kaufman's partial pivoting,
// with 1x1 and 2x2 pivots. Inertia is the count of negative pivots (2x2 pivots by their
// determinant), as Ipopt's inertia correction needs.
//
// The analysis keeps its ordering in IKEEP (3N integers, the only array MA27 keeps between the
// analysis and the factorization); the factorization stores its fronts in A and IW, sized by the
// analysis' estimates INFO(5) and INFO(6) and enlarged on request (IFLAG -4 / -3, as MA27).
// Status codes as MA27's: IFLAG 0 success, 1 indices out of range (ignored), 3 singular (INFO(2)
// the pivots found before a zero one), -3 / -4 workspace too small (INFO(2) the size needed), -1 N out of range, -2 NZ out of
// range, -6 an entry that does not fit the analysed structure. All entry points are reentrant: state
// lives in the caller's arrays and in thread-local scratch.

namespace wingswarm::core::kkt_ldl {

/// MA27ID: default controls. CNTL(1) = 0.01 is the pivot threshold u; the rest are unused.
void initialize(int* icntl, double* cntl);

/// MA27AD: ordering and block structure of the pattern (IRN, ICN 1-based, either triangle,
/// duplicates allowed). NSTEPS returns the number of levels; INFO(5), INFO(6) the recommended LA
/// and LIW; OPS the flops of a factorization without delayed pivots.
void analyse(int* n, int* nz, const int* irn, const int* icn, int* iw, int* liw, int* ikeep,
             int* iw1, int* nsteps, int* iflag, int* icntl, double* cntl, int* info, double* ops);

/// MA27BD: factorizes the values A(1..NZ) (summed over duplicates) into A and IW. INFO(15) is the
/// number of negative eigenvalues; MAXFRT returns N (the size of W the solve needs).
void factorize(int* n, int* nz, const int* irn, const int* icn, double* a, int* la, int* iw,
               int* liw, int* ikeep, int* nsteps, int* maxfrt, int* iw1, int* icntl, double* cntl,
               int* info);

/// MA27CD: solves A x = RHS in place with the factors of the last successful factorize().
void solve(int* n, double* a, int* la, int* iw, int* liw, double* w, int* maxfrt, double* rhs,
           int* iw1, int* nsteps, int* icntl, double* cntl);

/// Registers the four as Ipopt's MA27 (once per process; later calls do nothing).
void register_with_ipopt();

}  // namespace wingswarm::core::kkt_ldl
