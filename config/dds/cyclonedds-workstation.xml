<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Cyclone DDS 0.10 configuration of a hapticd workstation on a real network (hapticd.ini's
  dds.config_file; docs/SECURITY.md). Edit the two marked places for your site:

  - one named interface: the one the viewers' and operators' hosts are reached on (ip -br link);
    DDS never goes out on any other;
  - multicast off: discovery is unicast to the peers listed, nobody else is found or answered;
  - the peers: this host (local tools) and each host allowed to run a viewer, recorder or
    operator tool, by address.

  The daemon refuses to run on this file with dds.security = off (a non-loopback interface),
  unless dds.allow_insecure_network = true: make a keystore first (hapticd-keystore).
-->
<CycloneDDS xmlns="https://cdds.io/config">
  <Domain Id="any">
    <General>
      <Interfaces>
        <!-- EDIT: the workstation's network interface -->
        <NetworkInterface name="eth0" />
      </Interfaces>
      <AllowMulticast>false</AllowMulticast>
    </General>
    <Discovery>
      <ParticipantIndex>auto</ParticipantIndex>
      <MaxAutoParticipantIndex>40</MaxAutoParticipantIndex>
      <Peers>
        <Peer Address="127.0.0.1" />
        <!-- EDIT: one line per host allowed to run hapticd tools, e.g.
        <Peer Address="192.168.10.21" />
        -->
      </Peers>
    </Discovery>
  </Domain>
</CycloneDDS>
