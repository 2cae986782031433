#include "dem/pipeline/runtime/termination.hpp"

#include <csignal>
#include <string>

namespace dem::pipeline {

namespace {

volatile std::sig_atomic_t received = 0;

void remember_signal(int signal) {
  received = signal;
}

std::string signal_name(int signal) {
  if (signal == SIGTERM) return "SIGTERM";
  if (signal == SIGINT) return "SIGINT";
  return "signal " + std::to_string(signal);
}

}  // namespace

void catch_termination_signals() {
  std::signal(SIGTERM, remember_signal);
  std::signal(SIGINT, remember_signal);
}

int termination_signal() {
  return received;
}

Terminated::Terminated(int signal, uint64_t step)
    : std::runtime_error("terminated by " + signal_name(signal) + " at step " +
                         std::to_string(step) + "; the state reached is not written"),
      signal_(signal) {}

void throw_if_terminated(uint64_t step) {
  if (const int signal = received; signal != 0) throw Terminated(signal, step);
}

}  // namespace dem::pipeline
