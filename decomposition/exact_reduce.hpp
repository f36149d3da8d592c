#pragma once
/// \file
/// Reproducible reductions over ranks: element-wise sums of ExactSum values (128-bit fixed
/// point) added as integers modulo 2^128, so the result has the same bits whatever the rank
/// count, the split of the terms over ranks and the reduction tree MPI uses. Header-only so
/// that the output layer can use it without linking the communication layer.

#include "core/exact_sum.hpp"

#include <mpi.h>

#include <climits>
#include <span>
#include <stdexcept>
#include <vector>

namespace stalkdem::decomposition
{

namespace detail
{

inline void addUInt128(void* in, void* inout, int* len, MPI_Datatype*)
{
    const auto* a = static_cast<const UInt128*>(in);
    auto* b = static_cast<UInt128*>(inout);
    for (int k = 0; k < *len; ++k)
        b[k] += a[k];
}

} // namespace detail

/// Element-wise exact sums over `comm`, in place: on every rank (root < 0) or on `root` only.
inline void reduceExact(std::span<ExactSum> values, MPI_Comm comm, int root = -1)
{
    if (values.size() > static_cast<std::size_t>(INT_MAX))
        throw std::length_error("exact reduction: too many values for one MPI message");
    std::vector<UInt128> bits(values.size());
    for (std::size_t k = 0; k < values.size(); ++k)
        bits[k] = values[k].bits();
    MPI_Datatype type = MPI_DATATYPE_NULL;
    MPI_Op op = MPI_OP_NULL;
    MPI_Type_contiguous(static_cast<int>(sizeof(UInt128)), MPI_BYTE, &type);
    MPI_Type_commit(&type);
    MPI_Op_create(&detail::addUInt128, 1, &op);
    const int n = static_cast<int>(bits.size());
    if (root < 0)
        MPI_Allreduce(MPI_IN_PLACE, bits.data(), n, type, op, comm);
    else
    {
        int rank = 0;
        MPI_Comm_rank(comm, &rank);
        MPI_Reduce(rank == root ? MPI_IN_PLACE : bits.data(), bits.data(), n, type, op, root, comm);
    }
    MPI_Op_free(&op);
    MPI_Type_free(&type);
    for (std::size_t k = 0; k < values.size(); ++k)
        values[k].setBits(bits[k]);
}

} // namespace stalkdem::decomposition
