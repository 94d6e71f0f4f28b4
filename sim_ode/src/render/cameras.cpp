// cameras.cpp — the camera rig: snapshot on the physics thread, render on the cameras' thread (or in line),
// hand-over without ever blocking the real-time loop (cameras.hpp).
#include "tao/sim/cameras.hpp"

#include <pthread.h>
#include <sched.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <future>
#include <mutex>
#include <thread>

#include "gl_context.hpp"
#include "renderer.hpp"
#include "scene_draw.hpp"

namespace tao::sim {

struct CameraRig::Impl {
  CameraOptions opt;
  std::vector<CameraSpec> cams;
  render::SceneBuilder builder;
  std::vector<render::Mesh> meshes;
  std::function<void(const Image&)> sink;
  std::vector<ObjectAppearance> extra;
  int64_t last_cycle = -1;
  double snapshot_us_max = 0;

  // The rendering side: used only on the thread that renders (the caller's in kSync).
  render::GlContext gl;
  std::unique_ptr<render::Renderer> renderer;
  std::string description;
  std::vector<Image> images;

  // Hand-over: staging (physics side) -> mailbox -> work (rendering side).
  std::mutex m;
  std::condition_variable cv;
  render::Frame staging, mailbox, work;
  bool full = false, busy = false, stop = false;
  std::thread thread;
  std::atomic<uint64_t> ticks{0}, frames{0}, dropped{0}, draws{0}, culled{0};

  bool open_gl(std::string* err) {
    if (!gl.open(opt.device, err)) return false;
    renderer = std::make_unique<render::Renderer>();
    if (!renderer->init(meshes, cams, opt.msaa, opt.cull, err)) return false;
    description = gl.description() + ", " + std::to_string(renderer->msaa()) + "x MSAA";
    return true;
  }
  void close_gl() {
    renderer.reset();  // with the context current
    gl.close();
  }
  void render_and_deliver(const render::Frame& f) {
    renderer->render(f, &images);
    draws = renderer->draws();
    culled = renderer->culled();
    ++frames;
    if (sink)
      for (const Image& im : images) sink(im);
  }
  void loop(std::promise<std::string>* ready) {
    // The cameras never compete with the 1 kHz loop for its priority (whatever the creating thread had).
    sched_param sp{};
    pthread_setschedparam(pthread_self(), SCHED_OTHER, &sp);
    std::string err;
    const bool ok = open_gl(&err);
    ready->set_value(ok ? "" : err);
    if (!ok) {
      close_gl();
      return;
    }
    while (true) {
      {
        std::unique_lock<std::mutex> l(m);
        cv.wait(l, [&] { return full || stop; });
        if (!full) break;  // stopped, nothing left to render
        std::swap(mailbox, work);
        full = false;
        busy = true;
      }
      cv.notify_all();
      render_and_deliver(work);
      {
        std::lock_guard<std::mutex> l(m);
        busy = false;
      }
      cv.notify_all();
    }
    close_gl();
  }
};

CameraRig::CameraRig() : impl_(std::make_unique<Impl>()) {}

CameraRig::~CameraRig() {
  Impl& x = *impl_;
  if (x.thread.joinable()) {
    {
      std::lock_guard<std::mutex> l(x.m);
      x.stop = true;
    }
    x.cv.notify_all();
    x.thread.join();
  } else {
    x.close_gl();
  }
}

bool CameraRig::init(const Sim& sim, std::vector<CameraSpec> cams, const CameraOptions& opt, uint64_t seed,
                     std::string* err) {
  Impl& x = *impl_;
  x.opt = opt;
  if (opt.every < 1) {
    if (err) *err = "cameras: every must be >= 1 period";
    return false;
  }
  x.cams.clear();
  for (const std::string& name : opt.only) {
    bool found = false;
    for (const CameraSpec& c : cams) found = found || c.name == name;
    if (!found) {
      std::string names;
      for (const CameraSpec& c : cams) names += (names.empty() ? "" : ", ") + c.name;
      if (err) *err = "cameras: no camera '" + name + "' (the file has " + names + ")";
      return false;
    }
  }
  for (CameraSpec& c : cams) {
    bool want = opt.only.empty();
    for (const std::string& name : opt.only) want = want || c.name == name;
    if (!want) continue;
    if (opt.width > 0 && opt.height > 0) c.resize(opt.width, opt.height);
    x.cams.push_back(c);
  }
  std::vector<std::string> frames;
  for (const CameraSpec& c : x.cams) frames.push_back(c.frame);
  if (!x.builder.init(sim, frames, seed, err)) return false;
  for (const std::string& f : x.builder.mesh_files()) {
    render::Mesh m;
    if (!render::load_mesh(f, &m, err)) return false;
    x.meshes.push_back(std::move(m));
  }
  if (opt.mode == CameraOptions::Mode::kSync) {
    if (x.open_gl(err)) return true;
    x.close_gl();
    return false;
  }
  std::promise<std::string> ready;
  std::future<std::string> result = ready.get_future();
  x.thread = std::thread([&x, &ready] { x.loop(&ready); });
  const std::string e = result.get();
  if (e.empty()) return true;
  x.thread.join();
  if (err) *err = e;
  return false;
}

void CameraRig::set_sink(std::function<void(const Image&)> sink) { impl_->sink = std::move(sink); }

void CameraRig::set_extra_appearance(std::vector<ObjectAppearance> extra) { impl_->extra = std::move(extra); }

void CameraRig::on_period(const Sim& sim) {
  Impl& x = *impl_;
  if (sim.cycle() % x.opt.every != 0 || sim.cycle() == x.last_cycle) return;
  x.last_cycle = sim.cycle();
  const auto t0 = std::chrono::steady_clock::now();
  x.builder.build(sim, x.extra, &x.staging);
  const std::chrono::duration<double, std::micro> took = std::chrono::steady_clock::now() - t0;
  x.snapshot_us_max = std::max(x.snapshot_us_max, took.count());
  ++x.ticks;
  switch (x.opt.mode) {
    case CameraOptions::Mode::kSync:
      x.render_and_deliver(x.staging);
      return;
    case CameraOptions::Mode::kLockstep: {
      std::unique_lock<std::mutex> l(x.m);
      x.cv.wait(l, [&] { return !x.full; });  // only while the previous frame is still being taken up
      std::swap(x.staging, x.mailbox);
      x.full = true;
      break;
    }
    case CameraOptions::Mode::kRealtime: {
      std::unique_lock<std::mutex> l(x.m, std::try_to_lock);
      if (!l.owns_lock()) {  // the renderer is taking a frame this very moment: this one is late
        ++x.dropped;
        return;
      }
      if (x.full) ++x.dropped;  // the renderer is still busy with an older frame: the newest one replaces it
      std::swap(x.staging, x.mailbox);
      x.full = true;
      break;
    }
  }
  x.cv.notify_all();
}

void CameraRig::flush() {
  Impl& x = *impl_;
  if (!x.thread.joinable()) return;
  std::unique_lock<std::mutex> l(x.m);
  x.cv.wait(l, [&] { return !x.full && !x.busy; });
}

const std::vector<CameraSpec>& CameraRig::cameras() const { return impl_->cams; }

const std::string& CameraRig::renderer() const { return impl_->description; }

CameraStats CameraRig::stats() const {
  CameraStats s;
  s.ticks = impl_->ticks;
  s.frames = impl_->frames;
  s.dropped = impl_->dropped;
  s.bad_appearance = impl_->builder.bad_appearance();
  s.skipped_geoms = impl_->builder.skipped_geoms();
  s.snapshot_us_max = impl_->snapshot_us_max;
  s.draws = impl_->draws;
  s.culled = impl_->culled;
  return s;
}

}  // namespace tao::sim
