// libFuzzer target for one reader, chosen at compile time by MOCAPNOISE_FUZZ_READER
// (0 = C3D, 1 = CSV, 2 = TRC, 3 = series). A reader may reject input only with InputError;
// any other exception, a crash or a sanitizer report is a finding.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "mocapnoise/error.h"
#include "mocapnoise/io.h"

// libFuzzer's entry point (declared first: it is called from libFuzzer's main, not from here).
extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size);

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  mocapnoise::ReadOptions options;
  options.max_frames = 1 << 20;
  options.rate_hz = 100;
  std::string_view text(reinterpret_cast<const char*>(data), size);
  try {
#if MOCAPNOISE_FUZZ_READER == 0
    options.rate_hz.reset();
    mocapnoise::ReadC3d({data, size}, "fuzz.c3d", options);
#elif MOCAPNOISE_FUZZ_READER == 1
    mocapnoise::ReadCsv(text, "fuzz.csv", options);
#elif MOCAPNOISE_FUZZ_READER == 2
    mocapnoise::ReadTrc(text, "fuzz.trc", options);
#else
    mocapnoise::ReadSeries(text, "fuzz.txt", options);
#endif
  } catch (const mocapnoise::InputError&) {
  }
  return 0;
}
