// Replays every input the HTTP handler fuzzer once failed on (tests/fuzz/regressions/
// http_handler/) through the harness itself (tests/fuzz/harness_http_handler.cpp), which
// aborts on an exception out of the handler, a 5xx, or a malformed error body.

#include <gtest/gtest.h>

#include "../fuzz/replay.h"

#define LLVMFuzzerTestOneInput fuzz_http_handler_one_input
#include "../fuzz/harness_http_handler.cpp"
#undef LLVMFuzzerTestOneInput

TEST(FuzzRegressions, HttpHandlerInputsAreHandled) {
  const int n = polymorph::test::replay_regressions("http_handler", fuzz_http_handler_one_input);
  if (n == 0) GTEST_SKIP() << "no http_handler regression inputs";
  RecordProperty("inputs", n);
}
