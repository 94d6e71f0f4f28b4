// gl_context.hpp — a headless OpenGL 3.3+ core context through EGL, no window system: the cameras render into
// framebuffer objects (renderer.hpp). Which EGL device (EGL_EXT_platform_device), in this order:
//   device "auto" (default): the first hardware device (one without EGL_MESA_device_software: a GPU's driver,
//                 NVIDIA's or Mesa's), else Mesa's software device (llvmpipe), else Mesa's surfaceless platform
//                 (EGL_MESA_platform_surfaceless), else the default display;
//   "software":   Mesa's software rasterizer even where a GPU exists (the reference for bit-identical images);
//   "N":          EGL device N of eglQueryDevicesEXT.
// The environment variable TAO_EGL_DEVICE gives the default for "auto". One context per thread that renders:
// make_current() binds it to the calling thread.
#pragma once
#include <string>

namespace tao::sim::render {

class GlContext {
 public:
  GlContext() = default;
  ~GlContext() { close(); }
  GlContext(const GlContext&) = delete;
  GlContext& operator=(const GlContext&) = delete;

  // Open the display and create the context; current on the calling thread afterwards. False with a message
  // ("EGL: ...") when no EGL display or no desktop GL 3.3 core context can be had.
  bool open(const std::string& device, std::string* err);
  void close();
  bool make_current();
  void release();  // no context current on this thread
  // "llvmpipe (LLVM 15.0.6, 256 bits), OpenGL 4.5 (Core Profile) Mesa 22.3.6, EGL device 0 (software)"
  const std::string& description() const { return description_; }

 private:
  void* display_ = nullptr;  // EGLDisplay
  void* context_ = nullptr;  // EGLContext
  std::string description_;
};

}  // namespace tao::sim::render
