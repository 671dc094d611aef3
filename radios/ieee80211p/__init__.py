"""IEEE 802.11p radio: EDCA broadcast over the OFDM PHY at 10 MHz, in a SimPy environment (integer ns).

    medium = Medium(env, np.random.SeedSequence(seed), Ieee80211pConfig())
    radio = medium.add_radio(node_id)                 # nodes join and leave at run time
    medium.set_positions(node_ids, xy_m)              # every SUMO step; constant in between
    radio.send(payload, AccessCategory.BE, replace_key="awareness")
    medium.on_delivery = fn(frame, receiver_ids, rx_power_dbm, rx_end_ns)   # once per decoded frame
    radio.on_receive = fn(frame, rx_power_dbm, time_ns)                      # per receiver
    medium.remove_radio(node_id)
    medium.records.transmissions() / .receptions() / .drops()   # dicts of numpy columns
    medium.channel_busy_ratio()
"""

from radios.ieee80211p.config import ChannelConfig, Ieee80211pConfig, MacConfig, PhyConfig
from radios.ieee80211p.frames import AccessCategory, Frame, Reason
from radios.ieee80211p.medium import Medium, Radio

__all__ = ["AccessCategory", "ChannelConfig", "Frame", "Ieee80211pConfig", "MacConfig", "Medium", "PhyConfig",
           "Radio", "Reason"]
