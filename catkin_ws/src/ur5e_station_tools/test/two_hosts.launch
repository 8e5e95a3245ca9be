<?xml version="1.0"?>
<!-- The station over two hosts (issue 25, item 8): the detector in a second network namespace,
     reached over a veth link only, the rest on this one; every node listens on its host's link
     address (or the loopback) only, and the station picks. Not a .test: it needs the namespace,
     which scripts/run_tests makes (as root) and passes in: run it with the run_tests option
     two-hosts (make test runs it). -->
<launch>
  <arg name="netns" default="" doc="the detector's network namespace (made by scripts/run_tests)"/>
  <arg name="host_ip" default="" doc="this host's address on the link"/>
  <arg name="ns_ip" default="" doc="the detector host's address on the link"/>
  <arg name="veth" default="" doc="the link's interface name in the namespace"/>
  <include file="$(find ur5e_pybullet)/launch/station.launch">
    <arg name="seed" value="3"/>
    <arg name="belt_speed" value="0.10"/>
    <arg name="bottle_spacing" value="0.10"/>
    <arg name="lateral_jitter" value="0.01"/>
    <arg name="picking" value="true"/>
    <arg name="mode" value="auto"/>
    <arg name="controller_seed" value="3"/>
    <arg name="detection_launch_prefix" value="$(find ur5e_station_tools)/test/netns_exec $(arg netns) $(arg ns_ip) $(arg host_ip)"/>
  </include>
  <test test-name="test_two_hosts" pkg="ur5e_station_tools" type="test_two_hosts.py" time-limit="900">
    <param name="host_ip" value="$(arg host_ip)"/>
    <param name="ns_ip" value="$(arg ns_ip)"/>
    <param name="veth" value="$(arg veth)"/>
    <param name="placed_needed" value="3"/>
    <param name="sim_seconds" value="200"/>
  </test>
</launch>
