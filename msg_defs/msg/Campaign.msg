# A storm campaign, a science Target of Opportunity: the Earth sequence once in every
# every_s slot between start and end (model/rules.py Campaign), planned where it fits.

string id
builtin_interfaces/Time start
builtin_interfaces/Time end
# The raised cadence: 3 h to 24 h.
uint32 every_s
