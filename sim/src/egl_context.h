#pragma once
// Internal: a headless OpenGL 4.5 core context through EGL on Mesa's
// surfaceless platform (no window system, rendering into framebuffer objects).
#include <EGL/egl.h>

#include <string>

namespace scanimate::sim {

class EglContext {
 public:
  // Throws std::runtime_error with a readable reason when no display or
  // context can be created.
  EglContext();
  ~EglContext();
  EglContext(const EglContext&) = delete;
  EglContext& operator=(const EglContext&) = delete;

  // Makes the context current on the calling thread (cheap when it is).
  void MakeCurrent() const;

 private:
  EGLDisplay display_ = EGL_NO_DISPLAY;
  EGLContext context_ = EGL_NO_CONTEXT;
};

}  // namespace scanimate::sim
