#include "gl_functions.h"

#include <EGL/egl.h>

#include <mutex>

namespace scanimate::sim::gl {

#define SCANIMATE_GL_DEFINE(type, name) type name = nullptr;
SCANIMATE_GL_FUNCTIONS(SCANIMATE_GL_DEFINE)
#undef SCANIMATE_GL_DEFINE

bool LoadFunctions(std::string* missing) {
  static std::once_flag once;
  static std::string first_missing;
  std::call_once(once, [] {
#define SCANIMATE_GL_LOAD(type, name)                      \
  name = reinterpret_cast<type>(eglGetProcAddress(#name)); \
  if ((name) == nullptr && first_missing.empty()) first_missing = #name;
    SCANIMATE_GL_FUNCTIONS(SCANIMATE_GL_LOAD)
#undef SCANIMATE_GL_LOAD
  });
  if (!first_missing.empty() && missing) *missing = first_missing;
  return first_missing.empty();
}

}  // namespace scanimate::sim::gl
