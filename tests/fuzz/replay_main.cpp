// Corpus replay and bounded mutation: a fuzz target's LLVMFuzzerTestOneInput linked with this main
// instead of libFuzzer, so that every build (release, ASan+UBSan) runs it as a ctest:
// - each committed input once (an input that once crashed a fuzzer stays a regression test);
// - then --mutations N inputs made from the corpus by a seeded mutator (bit flips, interesting
//   bytes and numbers, inserts, deletes, copies, truncations, splices), the same N inputs on
//   every machine, stopping early at --max-seconds. Without coverage guidance this is no
//   substitute for libFuzzer (tools/check --fuzz), but it puts every parser through thousands of
//   damaged inputs in every CI run, under ASan+UBSan in that build.
// A crash, a sanitizer report or an exception escaping the target fails the test and names the
// mutation; `--save-input K FILE` writes mutation K to FILE (and runs it) to reproduce.
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <random>
#include <string>
#include <string_view>
#include <vector>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size);
// Present only in a sanitizer build (then a sanitizer's report ends through it).
extern "C" void __sanitizer_set_death_callback(void (*callback)()) __attribute__((weak));

namespace {

using Bytes = std::vector<std::uint8_t>;

// What a crash report names: the input being run (the corpus file, or how to reproduce the
// mutation). Written before each run, read by the crash handlers.
char g_what[512] = "";

void write_str(const char* s) {
  ssize_t left = static_cast<ssize_t>(std::strlen(s));
  while (left > 0) {
    const ssize_t w = ::write(STDERR_FILENO, s, static_cast<std::size_t>(left));
    if (w <= 0) return;
    s += w;
    left -= w;
  }
}

void report_crash() {
  write_str("replay: the target crashed on ");
  write_str(g_what);
  write_str("\n");
}

extern "C" void on_fatal_signal(int sig) {
  report_crash();
  std::signal(sig, SIG_DFL);
  std::raise(sig);
}

void install_crash_reports() {
  // The targets' own oracles abort() or __builtin_trap(): signals no sanitizer handles by default.
  std::signal(SIGABRT, on_fatal_signal);
  std::signal(SIGILL, on_fatal_signal);
  if (__sanitizer_set_death_callback != nullptr) {
    // A sanitizer handles the other signals itself and calls this after its report.
    __sanitizer_set_death_callback(report_crash);
    return;
  }
  for (int sig : {SIGSEGV, SIGBUS, SIGFPE})
    std::signal(sig, on_fatal_signal);
}

/// Runs the target on a copy of exactly the input's size, as libFuzzer hands it over, so that
/// reads past the end are caught. An exception escaping the target is a crash, as in libFuzzer.
void run(const Bytes& input) {
  const Bytes data(input);
  try {
    (void)LLVMFuzzerTestOneInput(data.empty() ? nullptr : data.data(), data.size());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "replay: exception escaped the target: %s\n", e.what());
    report_crash();
    std::exit(1);
  } catch (...) {
    std::fprintf(stderr, "replay: non-standard exception escaped the target\n");
    report_crash();
    std::exit(1);
  }
}

bool read_file(const std::filesystem::path& file, Bytes& out) {
  std::ifstream in(file, std::ios::binary);
  if (!in) return false;
  out.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  return true;
}

// ---- the mutator ----------------------------------------------------------------------------

class Mutator {
 public:
  Mutator(std::uint64_t seed, const std::vector<Bytes>& corpus, std::size_t max_size)
      : rng_(seed), corpus_(corpus), max_size_(max_size) {}

  /// The next input: a corpus entry with 1 to 4 stacked mutations.
  Bytes next() {
    Bytes b = corpus_[below(corpus_.size())];
    const std::size_t n = 1 + below(4);
    for (std::size_t i = 0; i < n; ++i)
      mutate(b);
    if (b.size() > max_size_) b.resize(max_size_);
    return b;
  }

 private:
  std::size_t below(std::size_t n) { return n == 0 ? 0 : static_cast<std::size_t>(rng_() % n); }

  void mutate(Bytes& b) {
    static constexpr std::uint8_t kBytes[] = {0x00, 0xff, 0x7f, 0x80, 0x01, '\n', '\r', '\t',
                                              ' ',  '=',  '[',  ']',  ';',  '#',  '-',  '+',
                                              '.',  'e',  '0',  '9',  ',',  '"',  '\\', '/'};
    static constexpr std::string_view kNumbers[] = {"nan",
                                                    "-nan",
                                                    "inf",
                                                    "-inf",
                                                    "0",
                                                    "-0",
                                                    "-1",
                                                    "1e308",
                                                    "1e309",
                                                    "-1e309",
                                                    "4.9e-324",
                                                    "2147483648",
                                                    "-2147483649",
                                                    "18446744073709551616",
                                                    "99999999999999999999999",
                                                    "0x10",
                                                    "1.5.5",
                                                    "",
                                                    "1e",
                                                    "+",
                                                    "00000000000000000000001"};
    switch (below(9)) {
      case 0:  // flip a bit
        if (!b.empty()) b[below(b.size())] ^= static_cast<std::uint8_t>(1u << below(8));
        break;
      case 1:  // an interesting byte
        if (!b.empty()) b[below(b.size())] = kBytes[below(std::size(kBytes))];
        break;
      case 2:  // a random byte
        if (!b.empty()) b[below(b.size())] = static_cast<std::uint8_t>(rng_());
        break;
      case 3: {  // insert bytes
        const std::size_t at = below(b.size() + 1);
        const std::size_t n = 1 + below(8);
        Bytes ins(n);
        for (auto& c : ins)
          c = below(2) != 0 ? kBytes[below(std::size(kBytes))] : static_cast<std::uint8_t>(rng_());
        b.insert(b.begin() + static_cast<std::ptrdiff_t>(at), ins.begin(), ins.end());
        break;
      }
      case 4: {  // delete a range
        if (b.empty()) break;
        const std::size_t at = below(b.size());
        const std::size_t n = 1 + below(std::min<std::size_t>(b.size() - at, 64));
        b.erase(b.begin() + static_cast<std::ptrdiff_t>(at),
                b.begin() + static_cast<std::ptrdiff_t>(at + n));
        break;
      }
      case 5: {  // copy a range elsewhere (repeated sections, keys, records)
        if (b.empty()) break;
        const std::size_t from = below(b.size());
        const std::size_t n = 1 + below(std::min<std::size_t>(b.size() - from, 256));
        const Bytes piece(b.begin() + static_cast<std::ptrdiff_t>(from),
                          b.begin() + static_cast<std::ptrdiff_t>(from + n));
        const std::size_t at = below(b.size() + 1);
        b.insert(b.begin() + static_cast<std::ptrdiff_t>(at), piece.begin(), piece.end());
        break;
      }
      case 6:  // truncate
        b.resize(below(b.size() + 1));
        break;
      case 7: {  // splice: this one's head, another's tail
        const Bytes& o = corpus_[below(corpus_.size())];
        const std::size_t cut = below(b.size() + 1);
        const std::size_t from = below(o.size() + 1);
        b.resize(cut);
        b.insert(b.end(), o.begin() + static_cast<std::ptrdiff_t>(from), o.end());
        break;
      }
      default: {  // replace a number (or any token of digits) with an interesting one
        std::vector<std::size_t> starts;
        for (std::size_t i = 0; i < b.size(); ++i) {
          const bool digit = b[i] >= '0' && b[i] <= '9';
          if (digit && (i == 0 || !((b[i - 1] >= '0' && b[i - 1] <= '9') || b[i - 1] == '.'))) {
            starts.push_back(i);
          }
        }
        if (starts.empty()) break;
        std::size_t at = starts[below(starts.size())];
        while (at > 0 && (b[at - 1] == '-' || b[at - 1] == '.'))
          --at;
        std::size_t end = at;
        while (end < b.size() &&
               ((b[end] >= '0' && b[end] <= '9') || b[end] == '.' || b[end] == 'e' ||
                b[end] == 'E' || b[end] == '-' || b[end] == '+')) {
          ++end;
        }
        const std::string_view num = kNumbers[below(std::size(kNumbers))];
        b.erase(b.begin() + static_cast<std::ptrdiff_t>(at),
                b.begin() + static_cast<std::ptrdiff_t>(end));
        b.insert(b.begin() + static_cast<std::ptrdiff_t>(at), num.begin(), num.end());
        break;
      }
    }
  }

  std::mt19937_64 rng_;
  const std::vector<Bytes>& corpus_;
  std::size_t max_size_;
};

int usage(const char* argv0) {
  std::fprintf(stderr,
               "usage: %s [--mutations N] [--seed S] [--max-seconds T] [--save-input K FILE] "
               "CORPUS_DIR_OR_FILE...\n",
               argv0);
  return 2;
}

bool parse_u64(const char* s, std::uint64_t& out) {
  char* end = nullptr;
  errno = 0;
  const unsigned long long v = std::strtoull(s, &end, 10);
  if (errno != 0 || end == s || *end != '\0' || s[0] == '-') return false;
  out = v;
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  std::uint64_t mutations = 0, seed = 1, save_k = 0;
  double max_seconds = 30.0;
  std::string save_file;
  std::vector<std::filesystem::path> inputs;
  for (int i = 1; i < argc; ++i) {
    const std::string_view a = argv[i];
    if (a == "--mutations" && i + 1 < argc) {
      if (!parse_u64(argv[++i], mutations)) return usage(argv[0]);
    } else if (a == "--seed" && i + 1 < argc) {
      if (!parse_u64(argv[++i], seed)) return usage(argv[0]);
    } else if (a == "--max-seconds" && i + 1 < argc) {
      char* end = nullptr;
      max_seconds = std::strtod(argv[++i], &end);
      if (end == argv[i] || *end != '\0' || !(max_seconds > 0.0)) return usage(argv[0]);
    } else if (a == "--save-input" && i + 2 < argc) {
      if (!parse_u64(argv[++i], save_k) || save_k == 0) return usage(argv[0]);
      save_file = argv[++i];
    } else if (a.starts_with("--")) {
      return usage(argv[0]);
    } else {
      inputs.emplace_back(a);
    }
  }
  if (inputs.empty()) return usage(argv[0]);
  install_crash_reports();

  // The corpus, in a fixed order (the mutations depend on it).
  std::vector<std::filesystem::path> files;
  try {
    for (const auto& p : inputs) {
      if (std::filesystem::is_directory(p)) {
        std::vector<std::filesystem::path> in_dir;
        for (const auto& e : std::filesystem::directory_iterator(p))
          if (e.is_regular_file()) in_dir.push_back(e.path());
        std::sort(in_dir.begin(), in_dir.end());
        files.insert(files.end(), in_dir.begin(), in_dir.end());
      } else {
        files.push_back(p);
      }
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "replay: %s\n", e.what());
    return 1;
  }
  if (files.empty()) {
    std::fprintf(stderr, "replay: no inputs in the corpus\n");
    return 1;
  }
  std::vector<Bytes> corpus;
  std::size_t largest = 0;
  for (const auto& f : files) {
    Bytes b;
    if (!read_file(f, b)) {
      std::fprintf(stderr, "replay: cannot read %s\n", f.c_str());
      return 1;
    }
    largest = std::max(largest, b.size());
    corpus.push_back(std::move(b));
  }

  if (save_k == 0) {
    for (std::size_t i = 0; i < files.size(); ++i) {
      std::snprintf(g_what, sizeof g_what, "%s", files[i].c_str());
      std::fprintf(stderr, "replay: %s (%zu bytes)\n", files[i].c_str(), corpus[i].size());
      run(corpus[i]);
    }
  }

  Mutator mutator(seed, corpus, std::max<std::size_t>(4096, 2 * largest));
  const auto t0 = std::chrono::steady_clock::now();
  const std::uint64_t last = save_k != 0 ? save_k : mutations;
  std::uint64_t done = 0;
  for (std::uint64_t k = 1; k <= last; ++k) {
    const Bytes input = mutator.next();
    if (save_k != 0 && k != save_k) continue;
    if (save_k != 0) {
      std::ofstream out(save_file, std::ios::binary);
      out.write(reinterpret_cast<const char*>(input.data()),
                static_cast<std::streamsize>(input.size()));
      if (!out) {
        std::fprintf(stderr, "replay: cannot write %s\n", save_file.c_str());
        return 1;
      }
      std::fprintf(stderr, "replay: mutation %llu (%zu bytes) written to %s; running it\n",
                   static_cast<unsigned long long>(k), input.size(), save_file.c_str());
    }
    std::snprintf(g_what, sizeof g_what,
                  "mutation %llu of seed %llu: %s --seed %llu --save-input %llu FILE CORPUS... "
                  "writes it to FILE",
                  static_cast<unsigned long long>(k), static_cast<unsigned long long>(seed),
                  argv[0], static_cast<unsigned long long>(seed),
                  static_cast<unsigned long long>(k));
    run(input);
    ++done;
    if (save_k == 0 &&
        std::chrono::steady_clock::now() - t0 > std::chrono::duration<double>(max_seconds)) {
      std::printf("replay: stopped at --max-seconds %g after %llu of %llu mutations\n", max_seconds,
                  static_cast<unsigned long long>(done),
                  static_cast<unsigned long long>(mutations));
      break;
    }
  }
  // What LeakSanitizer reports at exit covers every input run, not the last one.
  std::snprintf(g_what, sizeof g_what,
                "exit, after all %llu mutations of seed %llu (a leak report covers every input; "
                "--save-input K runs one)",
                static_cast<unsigned long long>(done), static_cast<unsigned long long>(seed));
  std::printf("replay: %zu inputs and %llu mutations (seed %llu), no crash\n",
              save_k != 0 ? std::size_t{0} : files.size(), static_cast<unsigned long long>(done),
              static_cast<unsigned long long>(seed));
  return 0;
}
