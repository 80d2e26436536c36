// libFuzzer target: any byte string through the spec parser and the expander. A SpecError is
// the expected answer to bad input; any other exception, crash, leak or hang is a bug.

#include <cstddef>
#include <cstdint>
#include <string>

#include "homeo/spec/spec.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const homeo::engine::Spec spec = homeo::engine::ParseSpecText(text, "fuzz.toml");
    const auto trials = homeo::engine::Expand(spec, 2000);
    for (const auto& t : trials) (void)homeo::engine::ParamsJson(t.params);
  } catch (const homeo::engine::SpecError&) {}
  return 0;
}
