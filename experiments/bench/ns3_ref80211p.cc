// The ns-3 reference workload of `python -m experiments.bench radio`: the same 802.11p channel in ns-3.
//
// N static nodes evenly spaced over --length metres (the line layout), each broadcasting a --payload
// byte frame every --interval seconds from a uniform random offset within the first interval, for
// --duration seconds: 802.11p OCB (Wifi80211pHelper, NqosWaveMacHelper), 6 Mbit/s in 10 MHz for every
// frame, 20 dBm, noise figure 7 dB, RX sensitivity -89 dBm, CCA energy detection -65 dBm, log-distance
// path loss (exponent 2, 47.86 dB at 1 m) followed by Nakagami fading with m = 3 at every distance: the
// settings of radios/ieee80211p/constants.py and of the bench. Frames go out through a packet socket
// (no IP/UDP header), so the MPDU is payload + LLC/SNAP + MAC header + FCS, as ours.
//
// Prints one line: nodes, frames sent, frames decoded (PHY RX ends) and the simulated time.
//
// Build (Debian bookworm ships ns-3 3.37, the version the bench compares against):
//   apt-get install libns3-dev libgsl-dev g++ pkg-config   (libns3-dev's .pc files link GSL)
//   g++ -O2 -o ns3_ref80211p experiments/bench/ns3_ref80211p.cc \
//       $(pkg-config --libs ns3-wave ns3-wifi ns3-mobility ns3-network ns3-propagation ns3-core)
//   NS3_REF80211P=$PWD/ns3_ref80211p python -m experiments.bench radio

#include "ns3/core-module.h"
#include "ns3/mobility-module.h"
#include "ns3/network-module.h"
#include "ns3/propagation-module.h"
#include "ns3/wave-module.h"
#include "ns3/wifi-module.h"

#include <iostream>
#include <vector>

using namespace ns3;

namespace
{

uint64_t g_sent = 0;
uint64_t g_decoded = 0;

void
CountDecoded(std::string, Ptr<const Packet>)
{
    ++g_decoded;
}

// Send one frame now and the next one `interval` later, while that is before `end`.
void
Beacon(Ptr<Socket> socket, uint32_t payload, Time interval, Time end)
{
    socket->Send(Create<Packet>(payload));
    ++g_sent;
    Time next = Simulator::Now() + interval;
    if (next < end)
    {
        Simulator::Schedule(interval, &Beacon, socket, payload, interval, end);
    }
}

} // namespace

int
main(int argc, char* argv[])
{
    uint32_t nodes = 100;
    double duration = 20.0;
    double length = 1000.0;
    double interval = 0.1;
    uint32_t payload = 200;
    uint32_t seed = 1;
    CommandLine cmd(__FILE__);
    cmd.AddValue("nodes", "number of nodes on the line", nodes);
    cmd.AddValue("duration", "seconds of beaconing", duration);
    cmd.AddValue("length", "length of the line, m", length);
    cmd.AddValue("interval", "beacon interval, s", interval);
    cmd.AddValue("payload", "payload bytes per frame", payload);
    cmd.AddValue("seed", "run number of the random streams", seed);
    cmd.Parse(argc, argv);
    if (nodes < 1 || duration <= 0 || interval <= 0 || length < 0)
    {
        std::cerr << "ns3_ref80211p: --nodes >= 1, --duration > 0, --interval > 0, --length >= 0" << std::endl;
        return 2;
    }
    RngSeedManager::SetRun(seed);

    NodeContainer fleet;
    fleet.Create(nodes);
    Ptr<ListPositionAllocator> positions = CreateObject<ListPositionAllocator>();
    for (uint32_t i = 0; i < nodes; ++i)
    {
        double x = nodes == 1 ? 0.0 : length * i / (nodes - 1);
        positions->Add(Vector(x, 0.0, 0.0));
    }
    MobilityHelper mobility;
    mobility.SetPositionAllocator(positions);
    mobility.SetMobilityModel("ns3::ConstantPositionMobilityModel");
    mobility.Install(fleet);

    YansWifiChannelHelper channel;
    channel.SetPropagationDelay("ns3::ConstantSpeedPropagationDelayModel");
    channel.AddPropagationLoss("ns3::LogDistancePropagationLossModel", "Exponent", DoubleValue(2.0),
                               "ReferenceDistance", DoubleValue(1.0), "ReferenceLoss", DoubleValue(47.86));
    channel.AddPropagationLoss("ns3::NakagamiPropagationLossModel", "m0", DoubleValue(3.0), "m1",
                               DoubleValue(3.0), "m2", DoubleValue(3.0));
    YansWifiPhyHelper phy;
    phy.SetChannel(channel.Create());
    phy.Set("TxPowerStart", DoubleValue(20.0));
    phy.Set("TxPowerEnd", DoubleValue(20.0));
    phy.Set("RxNoiseFigure", DoubleValue(7.0));
    phy.Set("RxSensitivity", DoubleValue(-89.0));
    phy.Set("CcaEdThreshold", DoubleValue(-65.0));
    // ns-3's default preamble detection drops every frame below -82 dBm; Veins' decider, which ours
    // follows, detects down to the RX sensitivity
    phy.SetPreambleDetectionModel("ns3::ThresholdPreambleDetectionModel", "MinimumRssi", DoubleValue(-89.0));

    NqosWaveMacHelper mac = NqosWaveMacHelper::Default();
    Wifi80211pHelper wifi = Wifi80211pHelper::Default();
    const StringValue mode("OfdmRate6MbpsBW10MHz");
    wifi.SetRemoteStationManager("ns3::ConstantRateWifiManager", "DataMode", mode, "ControlMode", mode,
                                 "NonUnicastMode", mode);
    NetDeviceContainer devices = wifi.Install(phy, mac, fleet);
    Config::Connect("/NodeList/*/DeviceList/*/$ns3::WifiNetDevice/Phy/PhyRxEnd",
                    MakeCallback(&CountDecoded));

    PacketSocketHelper sockets;
    sockets.Install(fleet);
    Ptr<UniformRandomVariable> offset = CreateObject<UniformRandomVariable>();
    const Time end = Seconds(duration);
    const Time period = Seconds(interval);
    std::vector<Ptr<Socket>> beaconing;
    for (uint32_t i = 0; i < nodes; ++i)
    {
        PacketSocketAddress broadcast;
        broadcast.SetSingleDevice(devices.Get(i)->GetIfIndex());
        broadcast.SetPhysicalAddress(devices.Get(i)->GetBroadcast());
        broadcast.SetProtocol(0x88DC); // the WSMP EtherType of IEEE 1609.3
        Ptr<Socket> socket = Socket::CreateSocket(fleet.Get(i), PacketSocketFactory::GetTypeId());
        socket->Bind();
        socket->Connect(broadcast);
        socket->ShutdownRecv(); // the bench counts PHY receptions: nothing reads the sockets
        beaconing.push_back(socket); // the node's protocol handler does not own its socket
        Time start = Seconds(offset->GetValue(0.0, interval));
        if (start < end)
        {
            Simulator::Schedule(start, &Beacon, socket, payload, period, end);
        }
    }

    Simulator::Stop(end + Seconds(1.0)); // every frame of the last interval is decided by then
    Simulator::Run();
    std::cout << "nodes=" << nodes << " sent=" << g_sent << " decoded=" << g_decoded
              << " simulated_s=" << Simulator::Now().GetSeconds() << std::endl;
    Simulator::Destroy();
    return 0;
}
