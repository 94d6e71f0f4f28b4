// gl_context.cpp — EGL display and context selection (gl_context.hpp).
#include "gl_context.hpp"

#include <EGL/egl.h>
#include <EGL/eglext.h>

#include <cstdlib>
#include <cstring>
#include <vector>

#include "gl.hpp"

namespace tao::sim::render {

namespace {

bool has_extension(const char* list, const char* name) {
  if (!list) return false;
  const size_t n = std::strlen(name);
  for (const char* p = list; (p = std::strstr(p, name)) != nullptr; p += n)
    if ((p == list || p[-1] == ' ') && (p[n] == ' ' || p[n] == '\0')) return true;
  return false;
}

std::string egl_error(const char* what) {
  char buf[96];
  std::snprintf(buf, sizeof buf, "EGL: %s failed (0x%04x)", what, static_cast<unsigned>(eglGetError()));
  return buf;
}

struct Candidate {
  EGLDisplay display = EGL_NO_DISPLAY;
  std::string name;
};

// The displays to try, best first (gl_context.hpp).
std::vector<Candidate> candidates(const std::string& want, std::string* err) {
  std::vector<Candidate> out;
  const char* client = eglQueryString(EGL_NO_DISPLAY, EGL_EXTENSIONS);
  auto get_platform_display =
      reinterpret_cast<PFNEGLGETPLATFORMDISPLAYEXTPROC>(eglGetProcAddress("eglGetPlatformDisplayEXT"));
  if (get_platform_display && has_extension(client, "EGL_EXT_platform_device")) {
    auto query_devices = reinterpret_cast<PFNEGLQUERYDEVICESEXTPROC>(eglGetProcAddress("eglQueryDevicesEXT"));
    auto query_string = reinterpret_cast<PFNEGLQUERYDEVICESTRINGEXTPROC>(eglGetProcAddress("eglQueryDeviceStringEXT"));
    EGLDeviceEXT devices[16];
    EGLint n = 0;
    if (query_devices && query_string && query_devices(16, devices, &n)) {
      std::vector<Candidate> hardware, software;
      for (EGLint i = 0; i < n; ++i) {
        const bool soft = has_extension(query_string(devices[i], EGL_EXTENSIONS), "EGL_MESA_device_software");
        Candidate c{get_platform_display(EGL_PLATFORM_DEVICE_EXT, devices[i], nullptr),
                    "EGL device " + std::to_string(i) + (soft ? " (software)" : " (hardware)")};
        if (c.display == EGL_NO_DISPLAY) continue;
        if (want == std::to_string(i)) return {c};
        (soft ? software : hardware).push_back(c);
      }
      if (!want.empty() && want != "auto" && want != "software") {
        if (err) *err = "EGL: no device '" + want + "' (" + std::to_string(n) + " devices)";
        return {};
      }
      if (want != "software") out.insert(out.end(), hardware.begin(), hardware.end());
      out.insert(out.end(), software.begin(), software.end());
    }
  }
  if (get_platform_display && has_extension(client, "EGL_MESA_platform_surfaceless")) {
    Candidate c{get_platform_display(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, nullptr), "EGL surfaceless"};
    if (c.display != EGL_NO_DISPLAY) out.push_back(c);
  }
  if (want != "software") {
    Candidate c{eglGetDisplay(EGL_DEFAULT_DISPLAY), "EGL default display"};
    if (c.display != EGL_NO_DISPLAY) out.push_back(c);
  }
  if (out.empty() && err) *err = "EGL: no display (is libegl-mesa0 installed?)";
  return out;
}

// A desktop GL 3.3 core context on `d` without a surface; nullptr (and *err) if the display cannot give one.
EGLContext create_context(EGLDisplay d, std::string* err) {
  EGLint major = 0, minor = 0;
  if (!eglInitialize(d, &major, &minor)) {
    *err = egl_error("eglInitialize");
    return EGL_NO_CONTEXT;
  }
  const char* ext = eglQueryString(d, EGL_EXTENSIONS);
  if (!has_extension(ext, "EGL_KHR_surfaceless_context")) {
    *err = "EGL: the display has no EGL_KHR_surfaceless_context";
    return EGL_NO_CONTEXT;
  }
  if (!eglBindAPI(EGL_OPENGL_API)) {
    *err = egl_error("eglBindAPI(EGL_OPENGL_API)");
    return EGL_NO_CONTEXT;
  }
  EGLConfig config = nullptr;
  const EGLint config_attribs[] = {EGL_SURFACE_TYPE, 0, EGL_RENDERABLE_TYPE, EGL_OPENGL_BIT, EGL_NONE};
  EGLint configs = 0;
  const bool configless = has_extension(ext, "EGL_KHR_no_config_context") || has_extension(ext, "EGL_MESA_configless_context");
  if ((!eglChooseConfig(d, config_attribs, &config, 1, &configs) || configs < 1) && !configless) {
    *err = "EGL: no config for desktop OpenGL";
    return EGL_NO_CONTEXT;
  }
  const EGLint attribs[] = {EGL_CONTEXT_MAJOR_VERSION, 3, EGL_CONTEXT_MINOR_VERSION, 3,
                            EGL_CONTEXT_OPENGL_PROFILE_MASK, EGL_CONTEXT_OPENGL_CORE_PROFILE_BIT, EGL_NONE};
  EGLContext c = eglCreateContext(d, configs > 0 ? config : EGL_NO_CONFIG_KHR, EGL_NO_CONTEXT, attribs);
  if (c == EGL_NO_CONTEXT) *err = egl_error("eglCreateContext (OpenGL 3.3 core)");
  return c;
}

}  // namespace

bool GlContext::open(const std::string& device, std::string* err) {
  close();
  // llvmpipe rasterizes in the thread that renders, not in its own pool (read when its screen is created, at
  // eglInitialize): at 96 x 96 handing three small frames to the pool's threads and waiting for them cost more
  // than the tiles (3 cameras with 4x MSAA here: p50 7.0 -> 4.5 ms a tick), and on a 2-core machine those
  // threads take the cores of the 1 kHz loops. The images are the same bytes either way (the same tiles,
  // binned the same). A caller's LP_NUM_THREADS is kept; a GPU's driver does not read it.
  setenv("LP_NUM_THREADS", "0", /*overwrite=*/0);
  std::string want = device;
  if (want.empty() || want == "auto") {
    const char* env = std::getenv("TAO_EGL_DEVICE");
    want = env && *env ? env : "auto";
  }
  std::string why;
  for (const Candidate& c : candidates(want, &why)) {
    EGLContext ctx = create_context(c.display, &why);
    if (ctx == EGL_NO_CONTEXT) continue;
    if (!eglMakeCurrent(c.display, EGL_NO_SURFACE, EGL_NO_SURFACE, ctx)) {
      why = egl_error("eglMakeCurrent");
      eglDestroyContext(c.display, ctx);
      continue;
    }
    display_ = c.display;
    context_ = ctx;
    description_ = std::string(reinterpret_cast<const char*>(glGetString(GL_RENDERER))) + ", OpenGL " +
                   reinterpret_cast<const char*>(glGetString(GL_VERSION)) + ", " + c.name;
    return true;
  }
  if (err) *err = why.empty() ? "EGL: no usable display" : why;
  return false;
}

void GlContext::close() {
  if (!context_) return;
  // The display stays initialised: EGL displays are per process and not reference counted, and another
  // context of this process may still use it.
  eglMakeCurrent(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
  eglDestroyContext(display_, context_);
  eglReleaseThread();
  context_ = nullptr;
  display_ = nullptr;
}

bool GlContext::make_current() {
  return context_ && eglMakeCurrent(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, context_);
}

void GlContext::release() {
  if (display_) eglMakeCurrent(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
}

}  // namespace tao::sim::render
