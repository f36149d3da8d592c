#pragma once
/// The first fracture of a press run, found in its time-series rows as they are written: the
/// first row where the load is `drop` below its running maximum (once that maximum exceeds
/// `arm`) with bonds broken since the maximum's row. The same condition, on the same rows, as
/// postproc's observables.first_fracture_samples, so a run stopped after it holds the rows
/// from which postproc reads the first fracture exactly as the whole run would.

#include <cstdint>
#include <limits>

namespace stalkdem
{

class FirstFractureWatch
{
  public:
    FirstFractureWatch(double drop, double arm) : _drop(drop), _arm(arm) {}

    /// One row: its time (s), the load (N) and the broken bonds of all ranks so far.
    void row(double time, double load, std::uint64_t broken)
    {
        if (seen())
            return;
        if (load > _peak) // strictly: the first row of an equal maximum is its row
        {
            _peak = load;
            _broken_at_peak = broken;
        }
        if (_peak > _arm && load < (1 - _drop) * _peak && broken > _broken_at_peak)
            _time = time;
    }

    bool seen() const { return _time < std::numeric_limits<double>::infinity(); }
    double time() const { return _time; } ///< of the row where the load had fallen
    double peak() const { return _peak; } ///< the running maximum before the fall

  private:
    double _drop, _arm;
    double _peak = -std::numeric_limits<double>::infinity();
    std::uint64_t _broken_at_peak = 0;
    double _time = std::numeric_limits<double>::infinity();
};

} // namespace stalkdem
