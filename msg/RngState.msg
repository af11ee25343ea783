# The state of one numpy PCG64 bit generator (numpy.random.PCG64.state), so a resumed run
# draws what an uninterrupted one would have drawn.
string bit_generator     # "PCG64"
uint64 state_high        # the 128-bit state, high and low words
uint64 state_low
uint64 increment_high    # the 128-bit increment
uint64 increment_low
bool has_uint32
uint32 uinteger
