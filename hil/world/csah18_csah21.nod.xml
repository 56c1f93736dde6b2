<?xml version="1.0" encoding="UTF-8"?>
<!--
  CSAH 18 / CSAH 21 / Southbridge Blvd, Scott County, Minnesota (the paper's site), simplified
  to a straight four-leg crossing. Local metres, the junction centre C at (0, 0), x east, y north.

  Geo-reference: <location> places (0, 0) at lat 44.7474, lon -93.3988 (an APPROXIMATE reference
  point near Savage / Prior Lake, not a surveyed position) in UTM zone 15N (WGS84):
  netOffset = -(easting, northing) of that point. hil/world/reference.py holds the same point;
  tests/hil/world checks the built network maps C back to it.
-->
<nodes>
    <location netOffset="-468430.66,-4954967.71" convBoundary="-1000.00,-1000.00,1000.00,1000.00" origBoundary="-93.4115,44.7384,-93.3861,44.7564" projParameter="+proj=utm +zone=15 +ellps=WGS84 +datum=WGS84 +units=m +no_defs"/>
    <node id="C" x="0.00" y="0.00" type="traffic_light" tl="C"/>
    <node id="S" x="0.00" y="-1000.00" type="dead_end"/>
    <node id="N" x="0.00" y="1000.00" type="dead_end"/>
    <node id="W" x="-1000.00" y="0.00" type="dead_end"/>
    <node id="E" x="1000.00" y="0.00" type="dead_end"/>
</nodes>
