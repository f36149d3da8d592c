/// \file
/// main() of the MPI tests (tests/parallel): starts MPI around GoogleTest and lets only rank 0
/// print results, so that mpiexec output reads like one run. A failure on any rank fails the
/// whole run: the exit code is the maximum over the ranks.

#include <gtest/gtest.h>
#include <mpi.h>

int main(int argc, char** argv)
{
    MPI_Init(&argc, &argv);
    ::testing::InitGoogleTest(&argc, argv);
    int rank = 0;
    MPI_Comm_rank(MPI_COMM_WORLD, &rank);
    if (rank != 0)
    {
        auto& listeners = ::testing::UnitTest::GetInstance()->listeners();
        // keep failures visible (they name the rank's assertion), drop the progress lines
        delete listeners.Release(listeners.default_result_printer());
    }
    int rc = RUN_ALL_TESTS();
    MPI_Allreduce(MPI_IN_PLACE, &rc, 1, MPI_INT, MPI_MAX, MPI_COMM_WORLD);
    MPI_Finalize();
    return rc;
}
