// udp transport: bus semantics (every other node gets every frame, never its own unless asked), buses stay
// apart, filters, malformed datagrams counted, and sockets that cannot leave loopback (ttl 0, loopback
// interface). Runs inside the private network namespace of `make test` (scripts/netns.sh).
#include <gtest/gtest.h>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cstring>
#include <string>

extern "C" {
#include "tao/can_msg.h"
#include "tao/can_transport.h"
}

namespace {

constexpr int64_t kWaitUs = 200000;  // loopback delivery is ~10 us; 200 ms only bounds a failing test
constexpr int64_t kNothingUs = 20000;

// Test buses on their own groups and ports (per process), so parallel ctest runs in one netns never mix.
std::string bus_spec(int k) {
  const unsigned port = 43000u + static_cast<unsigned>(getpid() % 5000) * 4u + static_cast<unsigned>(k);
  return "udp:test" + std::to_string(k) + "@239.255.99." + std::to_string(10 + k) + ":" + std::to_string(port);
}

canfd_frame frame(uint32_t id, uint8_t tag) {
  canfd_frame f{};
  f.can_id = id;
  f.len = 12;
  f.flags = CANFD_FDF | CANFD_BRS;
  for (int i = 0; i < 12; ++i) f.data[i] = static_cast<uint8_t>(tag + i);
  return f;
}

int send_frame(tao_can_bus_t *bus, canfd_frame f) { return tao_can_send(bus, &f); }

TEST(CanUdp, ThreeNodesOnOneBusEachReceiveTheOtherTwoButNotThemselves) {
  tao_can_bus_t node[3];
  for (auto &n : node) ASSERT_EQ(tao_can_open(&n, bus_spec(0).c_str(), nullptr), TAO_CAN_OK);
  for (int s = 0; s < 3; ++s) {
    ASSERT_EQ(send_frame(&node[s], frame(0x100u + static_cast<uint32_t>(s), static_cast<uint8_t>(s * 16))), TAO_CAN_OK);
  }
  for (int r = 0; r < 3; ++r) {
    bool seen[3] = {false, false, false};
    for (int k = 0; k < 2; ++k) {
      canfd_frame f{};
      uint64_t t = 0;
      ASSERT_EQ(tao_can_recv(&node[r], &f, &t, kWaitUs), TAO_CAN_OK) << "node " << r;
      const int from = static_cast<int>(f.can_id - 0x100u);
      ASSERT_TRUE(from >= 0 && from < 3);
      EXPECT_NE(from, r) << "a node must not hear itself";
      EXPECT_EQ(std::memcmp(f.data, frame(f.can_id, static_cast<uint8_t>(from * 16)).data, 12), 0);
      EXPECT_EQ(f.len, 12);
      EXPECT_TRUE(f.flags & CANFD_FDF);
      EXPECT_GT(t, 0u);
      seen[from] = true;
    }
    canfd_frame extra{};
    EXPECT_EQ(tao_can_recv(&node[r], &extra, nullptr, kNothingUs), TAO_CAN_TIMEOUT);
    EXPECT_EQ(seen[0] + seen[1] + seen[2], 2);
    // Its own frame never reached it: dropped by the kernel filter (nothing to count), or after recvfrom.
    EXPECT_EQ(node[r].udp_own_in_kernel, 1) << "SO_ATTACH_FILTER refused";
    EXPECT_EQ(node[r].stats.rx_own, node[r].udp_own_in_kernel ? 0u : 1u);
    EXPECT_EQ(node[r].stats.tx_frames, 1u);
  }
  for (auto &n : node) tao_can_close(&n);
}

TEST(CanUdp, RecvOwnDeliversTheNodesOwnFramesWhenAsked) {
  tao_can_opts_t opts{1};
  tao_can_bus_t a;
  ASSERT_EQ(tao_can_open(&a, bus_spec(1).c_str(), &opts), TAO_CAN_OK);
  ASSERT_EQ(send_frame(&a, frame(0x55, 1)), TAO_CAN_OK);
  canfd_frame f{};
  EXPECT_EQ(tao_can_recv(&a, &f, nullptr, kWaitUs), TAO_CAN_OK);
  EXPECT_EQ(f.can_id, 0x55u);
  tao_can_close(&a);
}

TEST(CanUdp, TwoBusesStayApart) {
  tao_can_bus_t a0, b0, a1, b1;
  ASSERT_EQ(tao_can_open(&a0, bus_spec(2).c_str(), nullptr), TAO_CAN_OK);
  ASSERT_EQ(tao_can_open(&b0, bus_spec(2).c_str(), nullptr), TAO_CAN_OK);
  ASSERT_EQ(tao_can_open(&a1, bus_spec(3).c_str(), nullptr), TAO_CAN_OK);
  ASSERT_EQ(tao_can_open(&b1, bus_spec(3).c_str(), nullptr), TAO_CAN_OK);
  ASSERT_EQ(send_frame(&a0, frame(0x10, 0)), TAO_CAN_OK);
  ASSERT_EQ(send_frame(&a1, frame(0x11, 0)), TAO_CAN_OK);
  canfd_frame f{};
  ASSERT_EQ(tao_can_recv(&b0, &f, nullptr, kWaitUs), TAO_CAN_OK);
  EXPECT_EQ(f.can_id, 0x10u);
  ASSERT_EQ(tao_can_recv(&b1, &f, nullptr, kWaitUs), TAO_CAN_OK);
  EXPECT_EQ(f.can_id, 0x11u);
  EXPECT_EQ(tao_can_recv(&b0, &f, nullptr, kNothingUs), TAO_CAN_TIMEOUT);
  EXPECT_EQ(tao_can_recv(&b1, &f, nullptr, kNothingUs), TAO_CAN_TIMEOUT);
  for (auto *b : {&a0, &b0, &a1, &b1}) tao_can_close(b);
}

TEST(CanUdp, DefaultBusNamesMapToDistinctLoopbackGroups) {
  tao_can_bus_t a, b;
  ASSERT_EQ(tao_can_open(&a, "udp:vcan0", nullptr), TAO_CAN_OK);
  ASSERT_EQ(tao_can_open(&b, "udp:vcan1", nullptr), TAO_CAN_OK);
  char da[80], db[80];
  EXPECT_STREQ(tao_can_describe(&a, da, sizeof(da)), "udp:vcan0@239.255.67.1:42001");
  EXPECT_STREQ(tao_can_describe(&b, db, sizeof(db)), "udp:vcan1@239.255.67.2:42002");
  tao_can_close(&a);
  tao_can_close(&b);
}

TEST(CanUdp, AutoFallsBackToUdpWhereTheInterfaceDoesNotExist) {
  tao_can_bus_t a;
  ASSERT_EQ(tao_can_open(&a, "auto:vcan7", nullptr), TAO_CAN_OK);
  EXPECT_EQ(a.kind, TAO_CAN_KIND_UDP);
  tao_can_close(&a);
  EXPECT_EQ(tao_can_open(&a, "socketcan:vcan7", nullptr), TAO_CAN_ENODEV);
  EXPECT_EQ(a.fd, -1);
}

TEST(CanUdp, BadSpecsAndFramesAreRefused) {
  tao_can_bus_t a;
  for (const char *spec : {"", "udp:", "tcp:vcan0", "udp:vcan0@10.0.0.1:4000", "udp:vcan0@239.255.1.1:0",
                           "udp:a b", "udp:vcan0@239.255.1.1:70000", "udp:xxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxx"}) {
    EXPECT_EQ(tao_can_open(&a, spec, nullptr), TAO_CAN_EINVAL) << spec;
  }
  ASSERT_EQ(tao_can_open(&a, bus_spec(0).c_str(), nullptr), TAO_CAN_OK);
  canfd_frame f = frame(0x1, 0);
  f.len = 13;  // not a CAN FD size
  EXPECT_EQ(tao_can_send(&a, &f), TAO_CAN_EINVAL);
  tao_can_filter_t many[TAO_CAN_MAX_FILTERS + 1] = {};
  EXPECT_EQ(tao_can_set_filters(&a, many, TAO_CAN_MAX_FILTERS + 1), TAO_CAN_EINVAL);
  tao_can_close(&a);
}

TEST(CanUdp, FiltersPassOnlyTheListedIds) {
  tao_can_bus_t tx, rx;
  ASSERT_EQ(tao_can_open(&tx, bus_spec(1).c_str(), nullptr), TAO_CAN_OK);
  ASSERT_EQ(tao_can_open(&rx, bus_spec(1).c_str(), nullptr), TAO_CAN_OK);
  const tao_can_filter_t only[2] = {{0x181, CAN_SFF_MASK}, {0x700, 0x7F0}};
  ASSERT_EQ(tao_can_set_filters(&rx, only, 2), TAO_CAN_OK);
  for (uint32_t id : {0x101u, 0x181u, 0x191u, 0x702u}) ASSERT_EQ(send_frame(&tx, frame(id, 0)), TAO_CAN_OK);
  canfd_frame f{};
  ASSERT_EQ(tao_can_recv(&rx, &f, nullptr, kWaitUs), TAO_CAN_OK);
  EXPECT_EQ(f.can_id, 0x181u);
  ASSERT_EQ(tao_can_recv(&rx, &f, nullptr, kWaitUs), TAO_CAN_OK);
  EXPECT_EQ(f.can_id, 0x702u);
  EXPECT_EQ(tao_can_recv(&rx, &f, nullptr, kNothingUs), TAO_CAN_TIMEOUT);
  EXPECT_EQ(rx.stats.rx_filtered, 2u);
  tao_can_close(&tx);
  tao_can_close(&rx);
}

TEST(CanUdp, MalformedDatagramsAreCountedAndSkipped) {
  tao_can_bus_t rx;
  ASSERT_EQ(tao_can_open(&rx, bus_spec(2).c_str(), nullptr), TAO_CAN_OK);
  // A foreign sender on the same group: a short datagram, an oversized one, a 72-byte one with len 65.
  const int s = socket(AF_INET, SOCK_DGRAM, 0);
  ASSERT_GE(s, 0);
  const unsigned char ttl = 0;
  setsockopt(s, IPPROTO_IP, IP_MULTICAST_TTL, &ttl, sizeof(ttl));
  sockaddr_in to{};
  to.sin_family = AF_INET;
  to.sin_port = htons(rx.udp_port);
  to.sin_addr.s_addr = htonl(rx.udp_group);
  uint8_t junk[200] = {};
  sendto(s, junk, 7, 0, reinterpret_cast<sockaddr *>(&to), sizeof(to));
  sendto(s, junk, 200, 0, reinterpret_cast<sockaddr *>(&to), sizeof(to));
  canfd_frame bad = frame(0x1, 0);
  bad.len = 65;
  sendto(s, &bad, sizeof(bad), 0, reinterpret_cast<sockaddr *>(&to), sizeof(to));
  canfd_frame good = frame(0x2, 0);
  sendto(s, &good, sizeof(good), 0, reinterpret_cast<sockaddr *>(&to), sizeof(to));
  close(s);
  canfd_frame f{};
  ASSERT_EQ(tao_can_recv(&rx, &f, nullptr, kWaitUs), TAO_CAN_OK);
  EXPECT_EQ(f.can_id, 0x2u);
  EXPECT_EQ(rx.stats.rx_malformed, 3u);
  tao_can_close(&rx);
}

TEST(CanUdp, SocketsCannotLeaveLoopback) {
  tao_can_bus_t a;
  ASSERT_EQ(tao_can_open(&a, bus_spec(0).c_str(), nullptr), TAO_CAN_OK);
  unsigned char ttl = 99, loop = 0;
  socklen_t l = sizeof(ttl);
  ASSERT_EQ(getsockopt(a.tx_fd, IPPROTO_IP, IP_MULTICAST_TTL, &ttl, &l), 0);
  EXPECT_EQ(ttl, 0) << "ttl 0: never forwarded past this host";
  l = sizeof(loop);
  ASSERT_EQ(getsockopt(a.tx_fd, IPPROTO_IP, IP_MULTICAST_LOOP, &loop, &l), 0);
  EXPECT_EQ(loop, 1);
  in_addr ifaddr{};
  l = sizeof(ifaddr);
  ASSERT_EQ(getsockopt(a.tx_fd, IPPROTO_IP, IP_MULTICAST_IF, &ifaddr, &l), 0);
  EXPECT_EQ(ntohl(ifaddr.s_addr), INADDR_LOOPBACK);
  sockaddr_in src{};
  l = sizeof(src);
  ASSERT_EQ(getsockname(a.tx_fd, reinterpret_cast<sockaddr *>(&src), &l), 0);
  EXPECT_EQ(ntohl(src.sin_addr.s_addr), INADDR_LOOPBACK) << "bound to 127.0.0.1: no other source address";
  tao_can_close(&a);
}

TEST(CanUdp, ProtocolFramesSurviveTheBusBitForBit) {
  tao_can_bus_t fw, robot;
  ASSERT_EQ(tao_can_open(&fw, bus_spec(3).c_str(), nullptr), TAO_CAN_OK);
  ASSERT_EQ(tao_can_open(&robot, bus_spec(3).c_str(), nullptr), TAO_CAN_OK);
  tao_e2e_tx_t tx;
  tao_e2e_rx_t rx;
  tao_e2e_tx_init(&tx);
  tao_e2e_rx_init(&rx);
  for (int k = 0; k < 50; ++k) {
    tao_can_joint_cmd_t cmd{};
    cmd.cycle = static_cast<uint8_t>(k);
    cmd.mode = TAO_CAN_MODE_POSITION;
    for (int j = 0; j < TAO_CAN_NJ; ++j) cmd.q_cmd_rad[j] = 0.01 * k - 0.1 * j;
    canfd_frame f{}, g{};
    ASSERT_EQ(tao_can_encode_joint_cmd(&tx, &cmd, &f), TAO_CAN_MSG_OK);
    ASSERT_EQ(tao_can_send(&fw, &f), TAO_CAN_OK);
    ASSERT_EQ(tao_can_recv(&robot, &g, nullptr, kWaitUs), TAO_CAN_OK);
    EXPECT_EQ(std::memcmp(&f, &g, sizeof(f)), 0);
    tao_can_msg_t m{};
    ASSERT_EQ(tao_can_decode(&rx, &g, &m), TAO_E2E_OK);
    EXPECT_EQ(m.u.joint_cmd.cycle, k);
  }
  tao_can_close(&fw);
  tao_can_close(&robot);
}

}  // namespace
