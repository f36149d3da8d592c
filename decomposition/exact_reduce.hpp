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

/// Element-wise exact sums over a communicator. Holds its MPI datatype and operation, made
/// once: the body loads are reduced in every step.
class ExactReducer
{
  public:
    explicit ExactReducer(MPI_Comm comm) : _comm(comm)
    {
        MPI_Type_contiguous(static_cast<int>(sizeof(UInt128)), MPI_BYTE, &_type);
        MPI_Type_commit(&_type);
        MPI_Op_create(&detail::addUInt128, 1, &_op);
    }
    ~ExactReducer()
    {
        int finalized = 0;
        MPI_Finalized(&finalized);
        if (finalized)
            return;
        MPI_Op_free(&_op);
        MPI_Type_free(&_type);
    }
    ExactReducer(const ExactReducer&) = delete;
    ExactReducer& operator=(const ExactReducer&) = delete;

    /// In place: on every rank (root < 0) or on `root` only.
    void reduce(std::span<ExactSum> values, int root = -1)
    {
        if (values.size() > static_cast<std::size_t>(INT_MAX))
            throw std::length_error("exact reduction: too many values for one MPI message");
        _bits.resize(values.size());
        for (std::size_t k = 0; k < values.size(); ++k)
            _bits[k] = values[k].bits();
        const int n = static_cast<int>(_bits.size());
        if (root < 0)
            MPI_Allreduce(MPI_IN_PLACE, _bits.data(), n, _type, _op, _comm);
        else
        {
            int rank = 0;
            MPI_Comm_rank(_comm, &rank);
            MPI_Reduce(rank == root ? MPI_IN_PLACE : _bits.data(), _bits.data(), n, _type, _op,
                       root, _comm);
        }
        for (std::size_t k = 0; k < values.size(); ++k)
            values[k].setBits(_bits[k]);
    }

  private:
    MPI_Comm _comm;
    MPI_Datatype _type = MPI_DATATYPE_NULL;
    MPI_Op _op = MPI_OP_NULL;
    std::vector<UInt128> _bits;
};

} // namespace stalkdem::decomposition
