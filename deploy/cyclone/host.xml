<?xml version="1.0" encoding="UTF-8"?>
<!--
  Cyclone DDS configuration of one host of a multi-host dofc deployment (deploy/README.md).
  The same settings as `dofc <node> --interface ADDRESS --peers A,B,...` (HostConfigXml in
  lib/transport/transport_options.hpp); use this file instead when you need more Cyclone
  settings than those flags give:

    CYCLONEDDS_URI=file:///etc/dofc/cyclone.xml dofc sa --all-interfaces ...

  Cyclone expands ${VAR} from the environment (the systemd units load /etc/dofc/dofc.env).
  Edit the <Peers> list: one <Peer> per host of the deployment (plant, coordinator, recorder,
  every S/A pair), this host included or not.
-->
<CycloneDDS xmlns="https://cdds.io/config">
  <Domain id="any">
    <General>
      <!-- Bind to this host's address on the control network only. -->
      <Interfaces>
        <NetworkInterface address="${DOFC_ADDRESS}"/>
      </Interfaces>
      <!-- Multicast off: discovery by unicast to the peers below (spacecraft buses and lab
           switches often drop or flood multicast). -->
      <AllowMulticast>false</AllowMulticast>
    </General>
    <Discovery>
      <!-- Fixed participant indices give fixed, firewall-friendly ports:
           7400 + 250 * domain + 10 + 2 * index (discovery) and + 11 (data). -->
      <ParticipantIndex>auto</ParticipantIndex>
      <MaxAutoParticipantIndex>7</MaxAutoParticipantIndex>
      <Peers>
        <Peer address="192.0.2.10"/>  <!-- plant -->
        <Peer address="192.0.2.11"/>  <!-- coordinator and recorder -->
        <Peer address="192.0.2.21"/>  <!-- sa-2 -->
        <Peer address="192.0.2.22"/>  <!-- sa-9 -->
      </Peers>
    </Discovery>
    <Sizing>
      <!-- Cyclone's receive buffers: 256 KiB instead of 1 MiB, so a process's resident memory
           settles within about a minute (HostConfigXml, kReceiveBufferKiB). -->
      <ReceiveBufferSize>256KiB</ReceiveBufferSize>
    </Sizing>
    <Internal>
      <!-- Room for a recorder or a pair that misses the CPU for tens of milliseconds. -->
      <SocketReceiveBufferSize min="default" max="4MB"/>
    </Internal>
  </Domain>
</CycloneDDS>
