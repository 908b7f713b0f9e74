/* navsafe-cyclone-ros2-drive: drives one robot of navsafe's ROS 2 bridge
 * from Eclipse Cyclone DDS (C API), with types that Cyclone's idlc generates
 * from the same IDL as navsafe's (idl/ros2/ros2_msgs.idl): it publishes a
 * geometry_msgs/Twist on rt/<robot>/cmd_vel at a fixed rate and reads
 * nav_msgs/Odometry on rt/<robot>/odom, then says whether the odometry
 * followed: the applied velocities equal the command and the robot moved
 * about v * t.
 *
 *   navsafe-cyclone-ros2-drive [--domain N] [--robot robot_0] [--v 0.3]
 *       [--w 0.2] [--seconds 5] [--rate 10]
 *
 * Cyclone settings (CYCLONEDDS_URI; docs/protocol.md, "Another DDS vendor"):
 * the types are @final (XCDR1, what Fast DDS 2.9 speaks); on a host without
 * multicast, name the interface and the peers. Exit codes: 0 followed,
 * 1 did not follow, 2 no odometry, 3 DDS error, 4 bad command line.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "dds/dds.h"
#include "ros2_msgs.h"

typedef struct {
  int domain;
  const char* robot;
  double v, w, seconds, rate;
} Args;

static int ParseArgs(int argc, char** argv, Args* a) {
  a->domain = 0;
  a->robot = "robot_0";
  a->v = 0.3;
  a->w = 0.2;
  a->seconds = 5.0;
  a->rate = 10.0;
  for (int i = 1; i < argc; i += 2) {
    if (i + 1 >= argc) return -1;
    char* end = NULL;
    const char* k = argv[i];
    const char* v = argv[i + 1];
    if (strcmp(k, "--robot") == 0) {
      a->robot = v;
      continue;
    }
    const double x = strtod(v, &end);
    if (end == v || *end != '\0' || !isfinite(x)) return -1;
    if (strcmp(k, "--domain") == 0 && x >= 0 && x <= 232 && x == floor(x)) {
      a->domain = (int)x;
    } else if (strcmp(k, "--v") == 0) {
      a->v = x;
    } else if (strcmp(k, "--w") == 0) {
      a->w = x;
    } else if (strcmp(k, "--seconds") == 0 && x > 0 && x <= 3600) {
      a->seconds = x;
    } else if (strcmp(k, "--rate") == 0 && x > 0 && x <= 1000) {
      a->rate = x;
    } else {
      return -1;
    }
  }
  return 0;
}

static double Now(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static double Yaw(const geometry_msgs_msg_dds__Quaternion_* q) { return 2.0 * atan2(q->z, q->w); }

int main(int argc, char** argv) {
  Args a;
  if (ParseArgs(argc, argv, &a) != 0) {
    fprintf(stderr,
            "usage: %s [--domain N] [--robot NAME] [--v MPS] [--w RADPS] [--seconds S] "
            "[--rate HZ]\n",
            argv[0]);
    return 4;
  }
  char cmd_name[256], odom_name[256];
  snprintf(cmd_name, sizeof cmd_name, "rt/%s/cmd_vel", a.robot);
  snprintf(odom_name, sizeof odom_name, "rt/%s/odom", a.robot);

  const dds_entity_t p = dds_create_participant((dds_domainid_t)a.domain, NULL, NULL);
  if (p < 0) {
    fprintf(stderr, "dds_create_participant: %s\n", dds_strretcode(p));
    return 3;
  }
  /* ROS 2's default QoS (rmw_qos_profile_default): reliable, volatile,
   * keep last 10; no partition. */
  dds_qos_t* qos = dds_create_qos();
  dds_qset_reliability(qos, DDS_RELIABILITY_RELIABLE, DDS_MSECS(100));
  dds_qset_durability(qos, DDS_DURABILITY_VOLATILE);
  dds_qset_history(qos, DDS_HISTORY_KEEP_LAST, 10);
  const dds_entity_t cmd_t =
      dds_create_topic(p, &geometry_msgs_msg_dds__Twist__desc, cmd_name, NULL, NULL);
  const dds_entity_t odom_t =
      dds_create_topic(p, &nav_msgs_msg_dds__Odometry__desc, odom_name, NULL, NULL);
  const dds_entity_t writer = cmd_t < 0 ? cmd_t : dds_create_writer(p, cmd_t, qos, NULL);
  const dds_entity_t reader = odom_t < 0 ? odom_t : dds_create_reader(p, odom_t, qos, NULL);
  dds_delete_qos(qos);
  if (writer < 0 || reader < 0) {
    fprintf(stderr, "cannot create the endpoints: %s\n",
            dds_strretcode(writer < 0 ? writer : reader));
    dds_delete(p);
    return 3;
  }

  /* Wait (at most 10 s) for the first odometry: the bridge is there. */
  nav_msgs_msg_dds__Odometry_* odom = nav_msgs_msg_dds__Odometry___alloc();
  void* samples[1] = {odom};
  dds_sample_info_t info;
  int have = 0;
  const double wait_end = Now() + 10.0;
  while (!have && Now() < wait_end) {
    if (dds_take(reader, samples, &info, 1, 1) > 0 && info.valid_data) have = 1;
    dds_sleepfor(DDS_MSECS(20));
  }
  if (!have) {
    fprintf(stderr, "no odometry on %s within 10 s\n", odom_name);
    nav_msgs_msg_dds__Odometry__free(odom, DDS_FREE_ALL);
    dds_delete(p);
    return 2;
  }

  /* Drive: a Twist every 1/rate s; integrate the odometry's path (a jump of
   * more than 1 m is an episode reset, not motion). */
  geometry_msgs_msg_dds__Twist_ twist;
  memset(&twist, 0, sizeof twist);
  twist.linear.x = a.v;
  twist.angular.z = a.w;
  double x = odom->pose.pose.position.x, y = odom->pose.pose.position.y;
  double path_m = 0.0, last_v = 0.0, last_w = 0.0;
  long n_odom = 0;
  const double t0 = Now();
  double next = t0;
  while (Now() < t0 + a.seconds) {
    if (Now() >= next) {
      if (dds_write(writer, &twist) != DDS_RETCODE_OK) fprintf(stderr, "write failed\n");
      next += 1.0 / a.rate;
    }
    while (dds_take(reader, samples, &info, 1, 1) > 0) {
      if (!info.valid_data) continue;
      const double nx = odom->pose.pose.position.x, ny = odom->pose.pose.position.y;
      const double d = hypot(nx - x, ny - y);
      if (d < 1.0) path_m += d;
      x = nx;
      y = ny;
      last_v = odom->twist.twist.linear.x;
      last_w = odom->twist.twist.angular.z;
      ++n_odom;
    }
    dds_sleepfor(DDS_MSECS(5));
  }
  /* Stop the robot before leaving. */
  memset(&twist, 0, sizeof twist);
  dds_write(writer, &twist);
  dds_sleepfor(DDS_MSECS(200));

  const double expected_m = fabs(a.v) * a.seconds;
  const int followed = n_odom > 0 && fabs(last_v - a.v) < 1e-6 && fabs(last_w - a.w) < 1e-6 &&
                       path_m > 0.5 * expected_m && path_m < 1.5 * expected_m + 0.1;
  printf(
      "%s: %ld odometry samples in %.1f s; applied v %.3f m/s (sent %.3f), w %.3f rad/s "
      "(sent %.3f); path %.2f m (about %.2f expected); heading %.3f rad: %s\n",
      a.robot, n_odom, a.seconds, last_v, a.v, last_w, a.w, path_m, expected_m,
      Yaw(&odom->pose.pose.orientation), followed ? "FOLLOWED" : "DID NOT FOLLOW");
  nav_msgs_msg_dds__Odometry__free(odom, DDS_FREE_ALL);
  dds_delete(p);
  return followed ? 0 : 1;
}
