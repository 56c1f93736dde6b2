<?xml version="1.0" encoding="UTF-8"?>
<!--
  Two through lanes per direction, 24.6 m/s (55 mph) everywhere, 3.6 m lanes, 1000 m legs
  (the approach from the leg end to the stop bar is about 985 m after the junction is cut out).
  Edge ids: <from>2<to>; the ego drives S2C -> C2N (northbound, signal group 2).
-->
<edges>
    <edge id="S2C" from="S" to="C" numLanes="2" speed="24.6" width="3.6" name="CSAH 21 northbound"/>
    <edge id="C2N" from="C" to="N" numLanes="2" speed="24.6" width="3.6" name="CSAH 21 northbound"/>
    <edge id="N2C" from="N" to="C" numLanes="2" speed="24.6" width="3.6" name="CSAH 21 southbound"/>
    <edge id="C2S" from="C" to="S" numLanes="2" speed="24.6" width="3.6" name="CSAH 21 southbound"/>
    <edge id="W2C" from="W" to="C" numLanes="2" speed="24.6" width="3.6" name="CSAH 18 eastbound"/>
    <edge id="C2E" from="C" to="E" numLanes="2" speed="24.6" width="3.6" name="CSAH 18 eastbound"/>
    <edge id="E2C" from="E" to="C" numLanes="2" speed="24.6" width="3.6" name="Southbridge Blvd westbound"/>
    <edge id="C2W" from="C" to="W" numLanes="2" speed="24.6" width="3.6" name="Southbridge Blvd westbound"/>
</edges>
