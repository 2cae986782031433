#pragma once
// A stage asked to stop, by SIGTERM (a batch system cancelling or pre-empting its job, a kill)
// or SIGINT (Ctrl-C), ends at its next time step: it records a failed event that names the
// signal and exits with 128 + the signal's number, as a process killed by it would, instead of
// vanishing without a trace in the provenance. It never writes the state it reached.
#include <cstdint>
#include <stdexcept>

namespace dem::pipeline {

// Replaces the default action of SIGTERM and SIGINT by a flag the loading loop checks.
void catch_termination_signals();
// The signal that asked the stage to stop, 0 while none has.
int termination_signal();

class Terminated : public std::runtime_error {
 public:
  Terminated(int signal, uint64_t step);
  int signal() const { return signal_; }

 private:
  int signal_;
};

// Throws Terminated once a termination signal has arrived.
void throw_if_terminated(uint64_t step);

}  // namespace dem::pipeline
