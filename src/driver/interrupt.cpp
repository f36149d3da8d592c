#include "driver/interrupt.hpp"

namespace stalkdem
{

namespace
{

// The one piece of process-wide mutable state in stalkdem: a signal handler can reach
// nothing else, and may only store to a volatile sig_atomic_t (C11 7.14.1.1).
volatile std::sig_atomic_t g_received = 0;

extern "C" void onInterrupt(int signal)
{
    if (g_received == 0)
        g_received = signal;
}

void install(int signal, struct sigaction* old)
{
    struct sigaction action
    {
    };
    action.sa_handler = onInterrupt;
    sigemptyset(&action.sa_mask);
    action.sa_flags = SA_RESTART; // blocking I/O in progress goes on rather than failing
    sigaction(signal, &action, old);
}

} // namespace

Interrupts::Interrupts()
{
    g_received = 0;
    install(SIGTERM, &_old_term);
    install(SIGINT, &_old_int);
    install(SIGUSR1, &_old_usr1);
}

Interrupts::~Interrupts()
{
    sigaction(SIGTERM, &_old_term, nullptr);
    sigaction(SIGINT, &_old_int, nullptr);
    sigaction(SIGUSR1, &_old_usr1, nullptr);
}

int Interrupts::received()
{
    return g_received;
}

const char* Interrupts::name(int signal)
{
    switch (signal)
    {
    case SIGTERM:
        return "SIGTERM";
    case SIGINT:
        return "SIGINT";
    case SIGUSR1:
        return "SIGUSR1";
    default:
        return "a signal";
    }
}

} // namespace stalkdem
