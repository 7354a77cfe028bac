# A histogram of the monitor (Ch. 8 of the seed): amplitude spectrum,
# gradient spectrum, rainflow load cycles, or the 2-D load-cycle histogram
# of T67 over wheel slip (Fig. 8.4). 1-D histograms leave the y_* fields empty.
#
# Topics: monitor/load_spectrum, monitor/gradient_spectrum (relative),
# reliable, transient local, depth 1, 1 Hz.

std_msgs/Header header              # stamp: time of the last sample included
string quantity                     # what is counted along x, e.g. "wheelset_shaft_torque_amplitude"
string unit                         # unit of the x bin edges, e.g. "N*m", "s/m", "1"
float64[] bin_edges                 # x bin edges, length nx + 1, ascending
string y_quantity                   # 2-D only: what is counted along y, e.g. "indirect_wheel_slip"
string y_unit                       # 2-D only: unit of the y bin edges
float64[] y_bin_edges               # 2-D only: y bin edges, length ny + 1 (empty for 1-D)
float64[] counts                    # counts per bin (row-major nx*ny for 2-D); cycles may be half (0.5)
uint32 events                       # number of vibration events (or samples) the histogram holds
float64 underflow                   # 1-D: events below the first bin edge (counts + underflow + overflow sum to events)
float64 overflow                    # 1-D: events above the last bin edge
