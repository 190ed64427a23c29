#include "egl_context.h"

#include <EGL/eglext.h>

#include <cstdio>
#include <cstring>
#include <stdexcept>
#include <string>

#include "gl_functions.h"

namespace scanimate::sim {
namespace {

bool HasExtension(const char* list, const char* name) {
  if (list == nullptr) return false;
  const std::size_t length = std::strlen(name);
  for (const char* p = list; (p = std::strstr(p, name)) != nullptr; p += length) {
    if ((p == list || p[-1] == ' ') && (p[length] == ' ' || p[length] == '\0')) return true;
  }
  return false;
}

[[noreturn]] void Fail(const std::string& what) {
  const EGLint error = eglGetError();
  std::string code;
  if (error != EGL_SUCCESS) {
    char buffer[32];
    std::snprintf(buffer, sizeof buffer, " (EGL error 0x%04x)", static_cast<unsigned>(error));
    code = buffer;
  }
  throw std::runtime_error("headless OpenGL unavailable: " + what + code +
                           "; needs Mesa's EGL with EGL_MESA_platform_surfaceless and OpenGL 4.5");
}

}  // namespace

EglContext::EglContext() {
  const char* client_extensions = eglQueryString(EGL_NO_DISPLAY, EGL_EXTENSIONS);
  if (!HasExtension(client_extensions, "EGL_MESA_platform_surfaceless")) {
    Fail("EGL client extension EGL_MESA_platform_surfaceless missing");
  }
  auto get_platform_display = reinterpret_cast<PFNEGLGETPLATFORMDISPLAYEXTPROC>(
      eglGetProcAddress("eglGetPlatformDisplayEXT"));
  if (get_platform_display == nullptr) Fail("no eglGetPlatformDisplayEXT");
  display_ = get_platform_display(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, nullptr);
  if (display_ == EGL_NO_DISPLAY) Fail("no surfaceless EGL display");
  EGLint major = 0, minor = 0;
  if (!eglInitialize(display_, &major, &minor)) Fail("eglInitialize failed");
  const char* extensions = eglQueryString(display_, EGL_EXTENSIONS);
  if (!HasExtension(extensions, "EGL_KHR_surfaceless_context")) {
    Fail("EGL_KHR_surfaceless_context missing");
  }
  if (!eglBindAPI(EGL_OPENGL_API)) Fail("eglBindAPI(EGL_OPENGL_API) failed");
  EGLConfig config = EGL_NO_CONFIG_KHR;
  if (!HasExtension(extensions, "EGL_KHR_no_config_context")) {
    const EGLint attributes[] = {EGL_RENDERABLE_TYPE, EGL_OPENGL_BIT, EGL_NONE};
    EGLint count = 0;
    if (!eglChooseConfig(display_, attributes, &config, 1, &count) || count < 1) {
      Fail("no EGL config for desktop OpenGL");
    }
  }
  const EGLint context_attributes[] = {EGL_CONTEXT_MAJOR_VERSION,
                                       4,
                                       EGL_CONTEXT_MINOR_VERSION,
                                       5,
                                       EGL_CONTEXT_OPENGL_PROFILE_MASK,
                                       EGL_CONTEXT_OPENGL_CORE_PROFILE_BIT,
                                       EGL_NONE};
  context_ = eglCreateContext(display_, config, EGL_NO_CONTEXT, context_attributes);
  if (context_ == EGL_NO_CONTEXT) Fail("cannot create an OpenGL 4.5 core context");
  if (!eglMakeCurrent(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, context_)) {
    eglDestroyContext(display_, context_);
    context_ = EGL_NO_CONTEXT;
    Fail("eglMakeCurrent without a surface failed");
  }
  std::string missing;
  if (!gl::LoadFunctions(&missing)) {
    eglMakeCurrent(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
    eglDestroyContext(display_, context_);
    context_ = EGL_NO_CONTEXT;
    Fail("OpenGL entry point " + missing + " missing");
  }
}

EglContext::~EglContext() {
  if (context_ == EGL_NO_CONTEXT) return;
  if (eglGetCurrentContext() == context_) {
    eglMakeCurrent(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
  }
  eglDestroyContext(display_, context_);
  // The display stays initialised: EGL displays are shared per process and
  // other renderers may still use it.
}

void EglContext::MakeCurrent() const {
  if (eglGetCurrentContext() == context_) return;
  if (!eglMakeCurrent(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, context_)) {
    throw std::runtime_error(
        "eglMakeCurrent failed: the renderer's OpenGL context is lost or current on another "
        "thread (use a renderer from one thread at a time)");
  }
}

}  // namespace scanimate::sim
