#pragma once
/// \file
/// Interrupt signals of a batch run (SIGTERM from a scheduler's time limit or `kill`, SIGINT
/// from Ctrl-C, SIGUSR1 for `mpirun`, which passes it on to every rank without killing them):
/// while an Interrupts object lives they only set a flag, and the run driver writes a
/// checkpoint at its next check and ends, so no work since the last checkpoint is lost.

#include <csignal>

namespace stalkdem
{

class Interrupts
{
  public:
    /// Installs the handlers (the previous ones come back when this object goes).
    Interrupts();
    ~Interrupts();
    Interrupts(const Interrupts&) = delete;
    Interrupts& operator=(const Interrupts&) = delete;

    /// The first signal received since construction, 0 if none.
    static int received();
    /// Its name ("SIGTERM", ...), or "signal N".
    static const char* name(int signal);

  private:
    struct sigaction _old_term
    {
    }, _old_int{}, _old_usr1{};
};

} // namespace stalkdem
