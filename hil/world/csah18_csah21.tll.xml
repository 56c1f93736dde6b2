<?xml version="1.0" encoding="UTF-8"?>
<!--
  Default fixed-time program (what sumo-gui shows when the network is opened alone). Each
  scenario replaces it with its own timing (hil.scenarios.signal). Two phases: CSAH 21
  (signal groups 6 and 2: links 0-3 of N2C and 8-11 of S2C) then CSAH 18 / Southbridge
  (groups 4 and 8: links 4-7 of E2C and 12-15 of W2C); each with 5.0 s yellow and 2.0 s
  all-red. Left turns are permissive (g).
-->
<tlLogics>
    <tlLogic id="C" type="static" programID="0" offset="0">
        <phase duration="40" state="GGGgrrrrGGGgrrrr"/>
        <phase duration="5" state="yyyyrrrryyyyrrrr"/>
        <phase duration="2" state="rrrrrrrrrrrrrrrr"/>
        <phase duration="25" state="rrrrGGGgrrrrGGGg"/>
        <phase duration="5" state="rrrryyyyrrrryyyy"/>
        <phase duration="2" state="rrrrrrrrrrrrrrrr"/>
    </tlLogic>
</tlLogics>
