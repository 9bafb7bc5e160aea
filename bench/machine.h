#pragma once
// What a benchmark ran on, printed first by each one: these machines are noisy, and a ratio
// means little without the CPU, its vector extensions and the load beside it.

#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>

namespace keepout::bench {

/// The CPU's model name (/proc/cpuinfo), the vector extensions the selection's dispatch looks
/// for, the hardware threads, and the load average (/proc/loadavg), on one line.
inline void PrintMachine(std::FILE* out = stdout) {
  std::string model = "unknown CPU";
  {
    std::ifstream cpuinfo("/proc/cpuinfo");
    for (std::string line; std::getline(cpuinfo, line);) {
      if (line.rfind("model name", 0) == 0) {
        model = line.substr(line.find(':') + 2);
        break;
      }
    }
  }
  std::string load = "?";
  {
    std::ifstream loadavg("/proc/loadavg");
    std::string one, five, fifteen;
    if (loadavg >> one >> five >> fifteen) load = one + " " + five + " " + fifteen;
  }
  std::string vectors;
#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
  __builtin_cpu_init();
  if (__builtin_cpu_supports("avx2")) vectors += " AVX2";
  if (__builtin_cpu_supports("fma")) vectors += " FMA";
  if (__builtin_cpu_supports("avx512f")) vectors += " AVX-512F";
  if (__builtin_cpu_supports("avx512bw")) vectors += " AVX-512BW";
#endif
  if (vectors.empty()) vectors = " none of AVX2, AVX-512";
  std::fprintf(out, "machine: %s, %u hardware threads, vectors:%s, load average %s\n",
               model.c_str(), std::thread::hardware_concurrency(), vectors.c_str(), load.c_str());
}

}  // namespace keepout::bench
