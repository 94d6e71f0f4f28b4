// tao_sim — the ODE emulator of the G1 arm as a process: the robot on the far end of one CAN FD bus.
// Ground truth and episode events on LCM; a per-cycle CSV log on request. `tao_sim --help`.
#include <getopt.h>
#include <lcm/lcm.h>
#include <sched.h>
#include <sys/mman.h>

#include <cinttypes>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <map>
#include <memory>
#include <string>

#include "tao/sim/cameras.hpp"
#include "tao/sim/runner.hpp"
#include "tao/sim/variant.hpp"
#include "tao_image_t.h"
#include "tao_sim_episode_t.h"
#include "tao_sim_truth_t.h"

namespace {

volatile std::sig_atomic_t g_stop = 0;
void on_signal(int) { g_stop = 1; }

const char* kDefaultLcm = "udpm://239.255.76.67:7667?ttl=0";

std::string task_list() {
  std::string s;
  for (const char* n : tao::sim::task_names()) s += (s.empty() ? "" : ", ") + std::string(n);
  return s;
}

const char* status_name(tao::sim::TaskOutcome::Status st) {
  switch (st) {
    case tao::sim::TaskOutcome::Status::kSuccess: return "success";
    case tao::sim::TaskOutcome::Status::kFailure: return "failure";
    default: return "pending";
  }
}

void usage(FILE* out) {
  std::fprintf(out,
               "usage: tao_sim --scene FILE [options]\n"
               "The ODE emulator of one AgiBot G1 arm: the robot side of the CAN FD bus (sim_ode/README.md).\n"
               "\n"
               "  --scene FILE          scene file (sim_ode/scenes/*.toml); or --task\n"
               "  --task NAME           a task of the paper (%s): its scene sim_ode/scenes/tasks/NAME.toml\n"
               "                        (with --scene: the scene must be that task's)\n"
               "  --variant V           a task's trial conditions: id (default; drawn from the seed), ood (id + the\n"
               "                        task's out-of-domain perturbation), nominal (the scene as written)\n"
               "  --seed N              seed of every random quantity (ID conditions, sensor noise, perturbations);\n"
               "                        default 0\n"
               "  --can SPEC            bus: auto:vcan0 (default), udp:vcan0, udp:vcan0@239.255.67.1:42001,\n"
               "                        socketcan:vcan0\n"
               "  --mode lockstep|realtime\n"
               "                        lockstep (default): the emulator is the clock, one period per JOINT_CMD;\n"
               "                        realtime: its own 1 kHz clock with absolute deadlines\n"
               "  --duration S          episode limit [s] (default: the scene's episode.duration_s)\n"
               "  --max-cycles N        stop after N control periods (default: no limit)\n"
               "  --lockstep-timeout-ms N  wait for one period's command at most N ms, then fault (default: scene)\n"
               "  --max-timeouts N      consecutive lockstep timeouts that end the run as 'peer dead' (default 3)\n"
               "  --lcm URL             LCM URL (default %s); 'none' = no LCM.\n"
               "                        Only ttl=0 multicast or memq:// are accepted: nothing leaves the host.\n"
               "  --truth-every N       publish TAO_SIM_TRUTH every N periods (default 1; 0 = never)\n"
               "  --rt-priority N       realtime: SCHED_FIFO priority and mlockall, 0 = don't ask (default 70,\n"
               "                        below the firmware's 80); without the privilege it says so and runs\n"
               "  --log FILE            per-period CSV log (q, qd, tau, wrench read and true, faults; %%.17g)\n"
               "  --cameras LIST        cameras rendered and published (tao.image_t): 'all' (default), 'off', or\n"
               "                        names from the intrinsics file, e.g. head,wrist_right\n"
               "  --camera-every N      render on cycles k %% N == 0 (default 33: the firmware's TAO_STATE cycles)\n"
               "  --camera-size WxH     every camera at this size (default: the intrinsics file's, 96x96)\n"
               "  --camera-msaa N       samples per pixel (default 4; 1 = none)\n"
               "  --cameras-file FILE   intrinsics (default: the scene's render.cameras, else cameras.toml beside\n"
               "                        the URDF)\n"
               "  --gl-device D         EGL device: auto (a GPU if there is one, else llvmpipe), software, or N\n"
               "  --quiet               no progress lines on stderr\n"
               "  --help                this text\n"
               "\n"
               "LCM channels: TAO_SIM_TRUTH (tao.sim_truth_t), TAO_SIM_EPISODE (tao.sim_episode_t: events with the\n"
               "task's outcome), the cameras' TAO_CAMERA_HEAD, TAO_CAMERA_WRIST_RIGHT, TAO_CAMERA_WRIST_LEFT\n"
               "(tao.image_t). Exit status: 0 episode ended (success, failure or duration), 2 bad arguments or\n"
               "scene, 3 peer dead (lockstep), 4 bus error, 5 stopped by a signal.\n",
               task_list().c_str(), kDefaultLcm);
}

bool lcm_url_is_local(const std::string& url) {
  if (url.rfind("memq://", 0) == 0) return true;
  return url.rfind("udpm://", 0) == 0 && url.find("ttl=0") != std::string::npos;
}

struct Publisher {
  lcm_t* lcm = nullptr;
  int64_t truth_seq = 0, episode_seq = 0;
  int truth_every = 1;
  int8_t arm = 0;
  std::string scene;
  uint64_t seed = 0;

  void truth(const tao::sim::Sim& s) {
    if (!lcm || truth_every <= 0 || s.cycle() % truth_every != 0) return;
    const int n = s.num_joints();
    std::vector<double> q(static_cast<size_t>(n)), qd(q), tau(q), qsp(q);
    for (int i = 0; i < n; ++i) {
      q[static_cast<size_t>(i)] = s.q(i);
      qd[static_cast<size_t>(i)] = s.qd(i);
      tau[static_cast<size_t>(i)] = s.tau(i);
    }
    if (s.has_robot()) qsp = s.servo().q_sp();
    const auto& objs = s.objects();
    std::vector<tao_sim_object_t> o(objs.size());
    std::vector<std::string> names(objs.size());
    for (size_t i = 0; i < objs.size(); ++i) {
      names[i] = objs[i].name;
      o[i].name = names[i].data();
      const Eigen::Quaterniond qw(objs[i].pose.linear());
      for (int k = 0; k < 3; ++k) {
        o[i].p_world[k] = objs[i].pose.translation()[k];
        o[i].v_world[k] = objs[i].v[k];
        o[i].force_world[k] = objs[i].force[k];
      }
      o[i].quat_world[0] = qw.w();
      o[i].quat_world[1] = qw.x();
      o[i].quat_world[2] = qw.y();
      o[i].quat_world[3] = qw.z();
      o[i].in_contact = objs[i].in_contact;
      o[i].robot_contact = objs[i].robot_contact;
      o[i].penetration = objs[i].penetration;
      for (int k = 0; k < 3; ++k) o[i].size[k] = objs[i].size[k];
      o[i].mass = objs[i].mass;
      o[i].pump_travel = objs[i].pump_travel;
      o[i].pump_force = objs[i].pump_force;
      o[i].ink_left = objs[i].ink_left;
      for (int k = 0; k < 4; ++k) o[i].ink_box[k] = objs[i].ink_box[k];
      o[i].peel_longest = objs[i].peel_longest;
      o[i].peel_removed = objs[i].peel_removed;
      o[i].cut_depth = objs[i].cut_depth;
      o[i].cut_area = objs[i].cut_area;
      o[i].cut_position = objs[i].cut_position;
      o[i].can_full = static_cast<int8_t>(objs[i].can_full);
      o[i].in_bin = objs[i].in_bin;
      o[i].grasped = objs[i].grasped;
    }
    tao_sim_truth_t m{};
    m.utime = static_cast<int64_t>(s.time_s() * 1e6 + 0.5);
    m.seq = truth_seq++;
    m.cycle = s.cycle();
    m.arm = arm;
    m.num_joints = n;
    m.q = q.data();
    m.qd = qd.data();
    m.tau = tau.data();
    m.q_sp = qsp.data();
    for (int k = 0; k < 6; ++k) {
      m.wrench_true[k] = s.wrench_true()[static_cast<size_t>(k)];
      m.wrench_meas[k] = s.wrench_sensor()[static_cast<size_t>(k)];
    }
    m.faults = static_cast<int32_t>(s.faults());
    m.missed_cycles = s.missed_cycles();
    m.task_contact = s.task() && s.task()->contact();
    m.task_value = s.task() ? s.task()->outcome().value : 0.0;
    m.gripper_opening = s.gripper().present() ? s.gripper().opening() : 0.0;
    m.gripper_force = s.gripper().present() ? s.gripper().force() : 0.0;
    m.grasped_object = s.gripper().grasped();
    m.num_objects = static_cast<int32_t>(o.size());
    m.objects = o.data();
    tao_sim_truth_t_publish(lcm, "TAO_SIM_TRUTH", &m);
  }

  void event(const tao::sim::Sim& s, const tao::sim::Event& e) {
    if (!lcm) return;
    tao_sim_episode_t m{};
    m.utime = static_cast<int64_t>(static_cast<double>(e.cycle) * s.scene().dt_control * 1e6 + 0.5);
    m.seq = episode_seq++;
    m.cycle = e.cycle;
    m.kind = static_cast<int8_t>(e.kind);
    const tao::sim::TaskSpec& ts = s.scene().task;
    std::string sc = scene, reason = e.reason, task = ts.name, variant = ts.variant, instr = ts.instruction, cond;
    if (e.kind == tao::sim::Event::kStart)
      for (const auto& c : ts.conditions) cond += (cond.empty() ? "" : "; ") + c;
    m.scene = sc.data();
    m.seed = static_cast<int64_t>(seed);
    m.reason = reason.data();
    m.task = task.data();
    m.variant = variant.data();
    m.instruction = instr.data();
    m.conditions = cond.data();
    tao::sim::TaskOutcome none;
    const tao::sim::TaskOutcome& out = s.task() ? s.task()->outcome() : none;
    std::string code = out.code, criterion = out.criterion;
    m.status = static_cast<int8_t>(out.status);
    m.final = out.final;
    m.code = code.data();
    m.criterion = criterion.data();
    m.value = out.value;
    m.threshold = out.threshold;
    tao_sim_episode_t_publish(lcm, "TAO_SIM_EPISODE", &m);
  }
};

// The cameras' images on LCM (tao.image_t), from the cameras' thread: its own LCM instance, so that publishing
// never shares state with the physics thread's.
struct ImagePublisher {
  lcm_t* lcm = nullptr;
  std::map<std::string, int64_t> seq;  // per channel; filled before the first image (no insertion later)

  void publish(const tao::sim::Image& im) {
    if (!lcm) return;
    tao_image_t m{};
    m.utime = im.utime;
    m.cycle = im.cycle;
    m.seq = seq[im.channel]++;
    std::string camera = im.camera, encoding = "rgb8";
    m.camera = camera.data();
    m.width = im.width;
    m.height = im.height;
    m.encoding = encoding.data();
    m.size = static_cast<int32_t>(im.rgb.size());
    m.data = const_cast<uint8_t*>(im.rgb.data());
    tao_image_t_publish(lcm, im.channel.c_str(), &m);
  }
};

}  // namespace

int main(int argc, char** argv) {
  std::string scene_path, task_name, variant_arg = "id", can = "auto:vcan0", mode = "lockstep", lcm_url = kDefaultLcm,
              log_path;
  std::string cameras = "all", camera_size, cameras_file, gl_device;
  int camera_every = 33, camera_msaa = 4;
  uint64_t seed = 0;
  double duration = -1, lockstep_timeout_ms = -1;
  int64_t max_cycles = 0;
  int truth_every = 1, max_timeouts = 3, rt_priority = 70;
  bool quiet = false;
  enum { O_SCENE = 256, O_TASK, O_VARIANT, O_SEED, O_CAN, O_MODE, O_DUR, O_MAXC, O_LTO, O_MAXT, O_LCM, O_TRUTH, O_LOG, O_QUIET,
         O_HELP, O_PRIO, O_CAMS, O_CEVERY, O_CSIZE, O_CMSAA, O_CFILE, O_GLDEV };
  static const option opts[] = {{"scene", required_argument, nullptr, O_SCENE},
                                {"task", required_argument, nullptr, O_TASK},
                                {"variant", required_argument, nullptr, O_VARIANT},
                                {"seed", required_argument, nullptr, O_SEED},
                                {"can", required_argument, nullptr, O_CAN},
                                {"mode", required_argument, nullptr, O_MODE},
                                {"duration", required_argument, nullptr, O_DUR},
                                {"max-cycles", required_argument, nullptr, O_MAXC},
                                {"lockstep-timeout-ms", required_argument, nullptr, O_LTO},
                                {"max-timeouts", required_argument, nullptr, O_MAXT},
                                {"lcm", required_argument, nullptr, O_LCM},
                                {"truth-every", required_argument, nullptr, O_TRUTH},
                                {"rt-priority", required_argument, nullptr, O_PRIO},
                                {"log", required_argument, nullptr, O_LOG},
                                {"cameras", required_argument, nullptr, O_CAMS},
                                {"camera-every", required_argument, nullptr, O_CEVERY},
                                {"camera-size", required_argument, nullptr, O_CSIZE},
                                {"camera-msaa", required_argument, nullptr, O_CMSAA},
                                {"cameras-file", required_argument, nullptr, O_CFILE},
                                {"gl-device", required_argument, nullptr, O_GLDEV},
                                {"quiet", no_argument, nullptr, O_QUIET},
                                {"help", no_argument, nullptr, O_HELP},
                                {nullptr, 0, nullptr, 0}};
  auto number = [](const char* s, const char* what, double lo, double hi) {
    char* end = nullptr;
    const double v = std::strtod(s, &end);
    if (!end || *end || !(v >= lo && v <= hi)) {
      std::fprintf(stderr, "tao_sim: bad %s '%s' (expected %g .. %g)\n", what, s, lo, hi);
      std::exit(2);
    }
    return v;
  };
  int c;
  while ((c = getopt_long(argc, argv, "", opts, nullptr)) != -1) {
    switch (c) {
      case O_SCENE: scene_path = optarg; break;
      case O_TASK: task_name = optarg; break;
      case O_VARIANT: variant_arg = optarg; break;
      case O_SEED: seed = static_cast<uint64_t>(number(optarg, "--seed", 0, 9.007199254740992e15)); break;
      case O_CAN: can = optarg; break;
      case O_MODE: mode = optarg; break;
      case O_DUR: duration = number(optarg, "--duration", 0, 1e7); break;
      case O_MAXC: max_cycles = static_cast<int64_t>(number(optarg, "--max-cycles", 0, 1e12)); break;
      case O_LTO: lockstep_timeout_ms = number(optarg, "--lockstep-timeout-ms", 1, 3.6e6); break;
      case O_MAXT: max_timeouts = static_cast<int>(number(optarg, "--max-timeouts", 1, 1e6)); break;
      case O_LCM: lcm_url = optarg; break;
      case O_TRUTH: truth_every = static_cast<int>(number(optarg, "--truth-every", 0, 1e9)); break;
      case O_PRIO: rt_priority = static_cast<int>(number(optarg, "--rt-priority", 0, 99)); break;
      case O_LOG: log_path = optarg; break;
      case O_CAMS: cameras = optarg; break;
      case O_CEVERY: camera_every = static_cast<int>(number(optarg, "--camera-every", 1, 1e6)); break;
      case O_CSIZE: camera_size = optarg; break;
      case O_CMSAA: camera_msaa = static_cast<int>(number(optarg, "--camera-msaa", 1, 64)); break;
      case O_CFILE: cameras_file = optarg; break;
      case O_GLDEV: gl_device = optarg; break;
      case O_QUIET: quiet = true; break;
      case O_HELP: usage(stdout); return 0;
      default: usage(stderr); return 2;
    }
  }
  tao::sim::Variant variant = tao::sim::Variant::kId;
  if (!tao::sim::parse_variant(variant_arg, &variant)) {
    std::fprintf(stderr, "tao_sim: --variant %s: id, ood or nominal\n", variant_arg.c_str());
    return 2;
  }
  if (!task_name.empty()) {
    bool known = false;
    for (const char* n : tao::sim::task_names()) known = known || task_name == n;
    if (!known) {
      std::fprintf(stderr, "tao_sim: --task %s: one of %s\n", task_name.c_str(), task_list().c_str());
      return 2;
    }
    if (scene_path.empty()) scene_path = std::string(TAO_SIM_SCENES_DIR) + "/tasks/" + task_name + ".toml";
  }
  if (optind < argc || scene_path.empty() || (mode != "lockstep" && mode != "realtime")) {
    usage(stderr);
    return 2;
  }
  tao::sim::SceneSpec scene;
  std::string err;
  if (!tao::sim::load_scene(scene_path, &scene, &err)) {
    std::fprintf(stderr, "tao_sim: %s\n", err.c_str());
    return 2;
  }
  if (!task_name.empty() && scene.task.name != task_name) {
    std::fprintf(stderr, "tao_sim: --task %s, but scene %s is task '%s'\n", task_name.c_str(), scene_path.c_str(),
                 scene.task.name.c_str());
    return 2;
  }
  // A task's trial: its conditions from the seed (variant.hpp). A physics scene has no variants.
  if (!scene.task.name.empty() && !tao::sim::apply_variant(&scene, variant, seed, &err)) {
    std::fprintf(stderr, "tao_sim: %s: %s\n", scene_path.c_str(), err.c_str());
    return 2;
  }
  if (duration >= 0) scene.duration_s = duration;
  tao::sim::Sim sim;
  if (!sim.init(scene, seed, &err)) {
    std::fprintf(stderr, "tao_sim: scene %s: %s\n", scene_path.c_str(), err.c_str());
    return 2;
  }
  tao::sim::RobotBus bus;
  if (!bus.open(can, &err)) {
    std::fprintf(stderr, "tao_sim: %s\n", err.c_str());
    return 4;
  }
  Publisher pub;
  pub.truth_every = truth_every;
  pub.arm = scene.robot.arm == "left" ? 1 : 0;
  pub.scene = scene.name;
  pub.seed = seed;
  if (lcm_url != "none") {
    if (!lcm_url_is_local(lcm_url)) {
      std::fprintf(stderr, "tao_sim: refusing LCM URL '%s': only ttl=0 multicast or memq:// (nothing leaves the host)\n",
                   lcm_url.c_str());
      return 2;
    }
    pub.lcm = lcm_create(lcm_url.c_str());
    if (!pub.lcm) {
      std::fprintf(stderr, "tao_sim: cannot open LCM '%s' (multicast route on lo? run inside scripts/netns.sh)\n",
                   lcm_url.c_str());
      return 4;
    }
  }
  // The cameras: created before the real-time elevation below (their thread stays SCHED_OTHER).
  std::unique_ptr<tao::sim::CameraRig> rig;
  ImagePublisher images;
  const char* no_cameras = !scene.has_robot ? "the scene has no robot to carry them"
                           : !pub.lcm        ? "--lcm none, nothing to publish their images on"
                                             : nullptr;
  if (cameras == "all" && no_cameras) {  // the default, where it cannot apply
    if (!quiet) std::fprintf(stderr, "[tao_sim] no cameras: %s\n", no_cameras);
    cameras = "off";
  }
  if (cameras != "off") {
    tao::sim::CameraOptions co;
    co.mode = mode == "lockstep" ? tao::sim::CameraOptions::Mode::kLockstep : tao::sim::CameraOptions::Mode::kRealtime;
    co.every = camera_every;
    co.msaa = camera_msaa;
    co.device = gl_device;
    if (cameras != "all") co.only = tao::sim::split_commas(cameras);
    if (!camera_size.empty() && (std::sscanf(camera_size.c_str(), "%dx%d", &co.width, &co.height) != 2 ||
                                 co.width < 1 || co.height < 1 || co.width > 4096 || co.height > 4096)) {
      std::fprintf(stderr, "tao_sim: bad --camera-size '%s' (WxH, 1..4096)\n", camera_size.c_str());
      return 2;
    }
    std::vector<tao::sim::CameraSpec> specs;
    const std::string file = cameras_file.empty() ? tao::sim::cameras_file(scene) : cameras_file;
    rig = std::make_unique<tao::sim::CameraRig>();
    if (no_cameras) {
      std::fprintf(stderr, "tao_sim: --cameras %s: %s (use --cameras off)\n", cameras.c_str(), no_cameras);
      return 2;
    }
    if (!tao::sim::load_cameras(file, &specs, &err) || !rig->init(sim, specs, co, seed, &err)) {
      std::fprintf(stderr, "tao_sim: cameras: %s\n", err.c_str());
      return 2;
    }
    images.lcm = lcm_create(lcm_url.c_str());
    if (!images.lcm) {
      std::fprintf(stderr, "tao_sim: cannot open LCM '%s' for the cameras\n", lcm_url.c_str());
      return 4;
    }
    for (const auto& c : rig->cameras()) images.seq[c.channel] = 0;
    rig->set_sink([&images](const tao::sim::Image& im) { images.publish(im); });
    if (!quiet) {
      std::string names;
      for (const auto& c : rig->cameras())
        names += (names.empty() ? "" : ", ") + c.name + " " + std::to_string(c.width) + "x" + std::to_string(c.height);
      std::fprintf(stderr, "[tao_sim] cameras %s every %d periods: %s\n", names.c_str(), camera_every,
                   rig->renderer().c_str());
    }
  }
  std::unique_ptr<FILE, int (*)(FILE*)> log(nullptr, &std::fclose);
  if (!log_path.empty()) {
    log.reset(std::fopen(log_path.c_str(), "w"));
    if (!log) {
      std::fprintf(stderr, "tao_sim: cannot write log '%s'\n", log_path.c_str());
      return 2;
    }
    std::fprintf(log.get(), "cycle");
    for (const char* f : {"q", "qd", "tau"})
      for (int i = 1; i <= sim.num_joints(); ++i) std::fprintf(log.get(), ",%s%d", f, i);
    for (const char* f : {"y", "w"})
      for (const char* a : {"fx", "fy", "fz", "tx", "ty", "tz"}) std::fprintf(log.get(), ",%s_%s", f, a);
    std::fprintf(log.get(), ",faults\n");
  }
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);

  tao::sim::RunOptions ro;
  ro.lockstep = mode == "lockstep";
  ro.max_cycles = max_cycles;
  ro.lockstep_timeout_s = lockstep_timeout_ms > 0 ? lockstep_timeout_ms * 1e-3 : scene.lockstep_timeout_s;
  ro.max_lockstep_timeouts = max_timeouts;
  ro.stop = &g_stop;
  tao::sim::RunHooks hooks;
  hooks.on_cycle = [&](const tao::sim::Sim& s) {
    if (rig) rig->on_period(s);  // the state after this period, the one the next JOINT_STATE carries
    pub.truth(s);
    if (log) {
      FILE* f = log.get();
      std::fprintf(f, "%" PRId64, s.cycle());
      for (int i = 0; i < s.num_joints(); ++i) std::fprintf(f, ",%.17g", s.q(i));
      for (int i = 0; i < s.num_joints(); ++i) std::fprintf(f, ",%.17g", s.qd(i));
      for (int i = 0; i < s.num_joints(); ++i) std::fprintf(f, ",%.17g", s.tau(i));
      for (double v : s.wrench_sensor()) std::fprintf(f, ",%.17g", v);
      for (double v : s.wrench_true()) std::fprintf(f, ",%.17g", v);
      std::fprintf(f, ",%u\n", s.faults());
    }
    if (!quiet && s.cycle() % 1000 == 0)
      std::fprintf(stderr, "[tao_sim] t = %.1f s, faults %s\n", s.time_s(), tao::sim::fault_names(s.faults()).c_str());
  };
  hooks.on_event = [&](const tao::sim::Sim& s, const tao::sim::Event& e) {
    pub.event(s, e);
    static const char* kinds[] = {"START", "SUCCESS", "FAILURE", "FAULT", "END"};
    if (!quiet) std::fprintf(stderr, "[tao_sim] cycle %" PRId64 ": %s %s\n", e.cycle, kinds[e.kind], e.reason.c_str());
  };
  std::string rt = "";
  if (!ro.lockstep && rt_priority > 0) {
    // Real time: the robot's own 1 kHz clock should not wait behind ordinary processes (as on the firmware).
    sched_param sp{};
    sp.sched_priority = rt_priority;
    const bool fifo = sched_setscheduler(0, SCHED_FIFO, &sp) == 0;
    // MCL_CURRENT only: the world is built; with MCL_FUTURE a later ODE allocation past RLIMIT_MEMLOCK would fail.
    const bool locked = mlockall(MCL_CURRENT) == 0;
    rt = std::string(", SCHED_FIFO ") + (fifo ? "granted" : "not permitted") + ", mlockall " + (locked ? "ok" : "not permitted");
    if (!fifo) std::fprintf(stderr, "[tao_sim] real time without SCHED_FIFO (not permitted here): deadlines may slip\n");
  }
  if (!quiet)
    std::fprintf(stderr, "[tao_sim] scene %s, seed %" PRIu64 ", %s%s, bus %s, LCM %s\n", scene.name.c_str(), seed,
                 mode.c_str(), rt.c_str(), bus.describe().c_str(), lcm_url.c_str());
  if (!quiet && !scene.task.name.empty()) {
    std::fprintf(stderr, "[tao_sim] task %s, variant %s: \"%s\"\n", scene.task.name.c_str(), scene.task.variant.c_str(),
                 scene.task.instruction.c_str());
    for (const auto& c : scene.task.conditions) std::fprintf(stderr, "[tao_sim]   %s\n", c.c_str());
  }
  pub.truth(sim);  // cycle 0, before the first SYNC: a scripted expert plans from it
  if (rig) rig->on_period(sim);  // cycle 0: the initial state
  const tao::sim::RunResult r = tao::sim::run_episode(sim, bus, ro, hooks);
  std::string camera_line;
  if (rig) {
    rig->flush();
    const tao::sim::CameraStats cs = rig->stats();
    camera_line = ", camera frames " + std::to_string(cs.frames) + " of " + std::to_string(cs.ticks) + " (dropped " +
                  std::to_string(cs.dropped) + ")";
    if (cs.bad_appearance) camera_line += ", task textures refused " + std::to_string(cs.bad_appearance);
  }
  const auto& n = bus.counters();
  std::fprintf(stderr,
               "[tao_sim] %s after %" PRId64 " periods (%.3f s wall, %.1fx real time); commands ok %" PRIu64
               ", stale %" PRIu64 ", missed %" PRIu64 ", rejected frames %" PRIu64 ", lockstep timeouts %" PRIu64
               ", deadline misses %" PRIu64 ", faults %s, contact points dropped %" PRIu64 "%s\n",
               r.reason.c_str(), r.cycles, r.wall_s, r.wall_s > 0 ? sim.time_s() / r.wall_s : 0.0, n.cmd_ok, n.cmd_stale,
               sim.commands_missed_total(), n.frames_bad, r.lockstep_timeouts, r.deadline_misses,
               tao::sim::fault_names(sim.faults()).c_str(), sim.contacts_dropped_total(), camera_line.c_str());
  if (const tao::sim::Task* t = sim.task()) {
    const tao::sim::TaskOutcome& o = t->outcome();
    std::fprintf(stderr, "[tao_sim] outcome: %s %s (%s %s = %.6g, threshold %.6g)%s%s\n", t->name(), status_name(o.status),
                 o.code.empty() ? "-" : o.code.c_str(), o.criterion.c_str(), o.value, o.threshold,
                 o.reason.empty() ? "" : ": ", o.reason.c_str());
  }
  rig.reset();  // its thread ends before the LCM it publishes on
  if (images.lcm) lcm_destroy(images.lcm);
  if (pub.lcm) lcm_destroy(pub.lcm);
  return static_cast<int>(r.exit);
}
