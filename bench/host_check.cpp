// What the host gives two threads, measured next to each benchmark round (make bench).
//
// A virtual machine's two vCPUs may be two physical cores or, for minutes at a time, the two
// hardware threads of one core. A latency-bound loop (one dependent chain) cannot tell these
// apart, since hardware threads interleave two chains for free; a throughput-bound one can:
// many independent vector multiply-adds fill a core's floating-point pipes, so two threads
// of one core share them and get about 1.0x the work of one, two cores about 2.0x. A pass
// over arrays larger than a core's own caches does the same for the memory system (shared
// caches and memory, and whoever else the host runs on them), and the cache-line round trip
// between the two threads tells how far apart they are (tens of ns inside one core complex,
// hundreds across complexes). Last, one thread pinned to each of the first two CPUs in turn
// tells whether one of them is slower than the other (a busy neighbour on its core), which
// holds a two-thread run back to the slower one. Prints JSON on stdout.
#include <CLI/CLI.hpp>

#include <pthread.h>
#include <sched.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <string>
#include <thread>
#include <vector>

namespace {

using Clock = std::chrono::steady_clock;
typedef double Lanes __attribute__((vector_size(32)));

// Independent chains: enough to cover the pipes' latency on any current x86 core.
constexpr int chains = 16;

double multiply_add_chains(long iterations, double seed) {
  Lanes x[chains];
  for (int k = 0; k < chains; ++k) x[k] = Lanes{} + (seed + k);
  const Lanes scale = Lanes{} + 0.9999999, offset = Lanes{} + 1e-7;
  for (long i = 0; i < iterations; ++i)
    for (int k = 0; k < chains; ++k) x[k] = x[k] * scale + offset;
  double sum = 0.0;
  for (int k = 0; k < chains; ++k) sum += x[k][0] + x[k][3];
  return sum;
}

// a = b + s c over arrays of its own, `passes` times; returns a value that uses every pass.
double triad_passes(std::vector<double>& a, const std::vector<double>& b,
                    const std::vector<double>& c, int passes) {
  double s = 0.5;
  for (int k = 0; k < passes; ++k) {
    for (size_t i = 0; i < a.size(); ++i) a[i] = b[i] + s * c[i];
    s = 0.5 + 1e-9 * a[k % a.size()];
  }
  return s;
}

// Seconds for `threads` threads each doing the same work(thread) at once.
template <class Work>
double timed_together(int threads, Work work) {
  std::vector<double> result(threads);
  const auto start = Clock::now();
  std::vector<std::thread> team;
  for (int t = 0; t < threads; ++t) team.emplace_back([&, t] { result[t] = work(t); });
  for (std::thread& member : team) member.join();
  const double seconds = std::chrono::duration<double>(Clock::now() - start).count();
  double sink = 0.0;
  for (double r : result) sink += r;
  if (sink == 0.123456789) std::puts("");  // keeps the loops from being optimised away
  return seconds;
}

double round_trip_ns(long exchanges) {
  alignas(64) std::atomic<long> turn{0};
  std::thread other([&] {
    for (long i = 0; i < exchanges; ++i) {
      while (turn.load(std::memory_order_acquire) != 2 * i + 1) {
      }
      turn.store(2 * i + 2, std::memory_order_release);
    }
  });
  const auto start = Clock::now();
  for (long i = 0; i < exchanges; ++i) {
    turn.store(2 * i + 1, std::memory_order_release);
    while (turn.load(std::memory_order_acquire) != 2 * i + 2) {
    }
  }
  const double ns = std::chrono::duration<double, std::nano>(Clock::now() - start).count();
  other.join();
  return ns / double(exchanges);
}

// The first two CPUs this process may run on, or fewer.
std::vector<int> first_two_cpus() {
  std::vector<int> cpus;
  cpu_set_t allowed;
  CPU_ZERO(&allowed);
  if (sched_getaffinity(0, sizeof allowed, &allowed) != 0) return cpus;
  for (int c = 0; c < CPU_SETSIZE && cpus.size() < 2; ++c)
    if (CPU_ISSET(c, &allowed)) cpus.push_back(c);
  return cpus;
}

// Seconds of work() on one thread pinned to cpu, or a negative value if it cannot be pinned.
template <class Work>
double timed_on_cpu(int cpu, Work work) {
  double seconds = -1.0;
  std::thread pinned([&] {
    cpu_set_t one;
    CPU_ZERO(&one);
    CPU_SET(cpu, &one);
    if (pthread_setaffinity_np(pthread_self(), sizeof one, &one) != 0) return;
    work();  // warms the caches of that CPU
    const auto start = Clock::now();
    work();
    seconds = std::chrono::duration<double>(Clock::now() - start).count();
  });
  pinned.join();
  return seconds;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Host check: two threads' vector throughput and cache-line round trip"};
  long iterations = 20'000'000;
  long exchanges = 200'000;
  // 6 MiB a thread: more than a core's own caches, about what a thread of the N20000 bench
  // touches in a step.
  double array_mib = 2.0;
  int passes = 400;
  int repeats = 3;
  app.add_option("--iterations", iterations, "multiply-add iterations per thread")
      ->check(CLI::Range(1L, 100'000'000'000L));
  app.add_option("--exchanges", exchanges, "ping-pong round trips")
      ->check(CLI::Range(1L, 100'000'000L));
  app.add_option("--array-mib", array_mib, "size of each of a thread's three arrays, MiB")
      ->check(CLI::Range(0.01, 4096.0));
  app.add_option("--passes", passes, "passes over the arrays")->check(CLI::Range(1, 100000));
  app.add_option("--repeats", repeats, "best of this many measurements")->check(CLI::Range(1, 100));
  CLI11_PARSE(app, argc, argv);

  const size_t length = static_cast<size_t>(array_mib * 1024 * 1024 / sizeof(double));
  // Each thread's arrays are first written by that thread, as the engine's are in its caches.
  std::vector<std::vector<double>> arrays(6);
  timed_together(2, [&](int t) {
    for (int k = 0; k < 3; ++k) arrays[3 * t + k].assign(length, 1.0);
    return 0.0;
  });
  auto arithmetic = [&](int t) { return multiply_add_chains(iterations, 1.0 + t); };
  auto triads = [&](int t) {
    return triad_passes(arrays[3 * t], arrays[3 * t + 1], arrays[3 * t + 2], passes);
  };
  // With one CPU the two threads of the ping-pong would take turns at the scheduler's pace.
  const std::vector<int> cpus = first_two_cpus();
  double one = 1e300, two = 1e300, one_memory = 1e300, two_memory = 1e300, trip = 1e300;
  for (int r = 0; r < repeats; ++r) {
    one = std::min(one, timed_together(1, arithmetic));
    two = std::min(two, timed_together(2, arithmetic));
    one_memory = std::min(one_memory, timed_together(1, triads));
    two_memory = std::min(two_memory, timed_together(2, triads));
    if (cpus.size() == 2) trip = std::min(trip, round_trip_ns(exchanges));
  }
  // The same mix of arithmetic and streaming on each CPU alone: the slower one's speed
  // relative to the faster's (1.0: even); null where two CPUs cannot be pinned.
  std::string relative_speed = "null";
  if (cpus.size() == 2) {
    auto mix = [&] { return arithmetic(0) + triads(0); };
    double best[2] = {1e300, 1e300};
    for (int r = 0; r < repeats; ++r)
      for (int k = 0; k < 2; ++k) {
        const double t = timed_on_cpu(cpus[k], mix);
        if (t > 0.0) best[k] = std::min(best[k], t);
      }
    if (best[0] < 1e300 && best[1] < 1e300)
      relative_speed = std::to_string(std::min(best[0], best[1]) / std::max(best[0], best[1]));
  }
  const double bytes = 3.0 * double(length) * sizeof(double) * passes;
  std::printf(
      "{\"two_thread_throughput_ratio\": %.3f, \"two_thread_bandwidth_ratio\": %.3f, "
      "\"one_thread_bandwidth_gb_s\": %.1f, \"cache_line_round_trip_ns\": %s, "
      "\"slower_cpu_relative_speed\": %s}\n",
      2.0 * one / two, 2.0 * one_memory / two_memory, bytes / one_memory / 1e9,
      cpus.size() == 2 ? std::to_string(trip).c_str() : "null", relative_speed.c_str());
  return 0;
}
