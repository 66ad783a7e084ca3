<?xml version="1.0" encoding="UTF-8"?>
<tdm id="CCSDS_TDM_VERS" version="2.0">
  <header>
    <CREATION_DATE>2024-01-01T00:00:00</CREATION_DATE>
    <ORIGINATOR>GONIOBIAS-TEST</ORIGINATOR>
  </header>
  <body>
    <segment>
      <metadata>
        <TIME_SYSTEM>UTC</TIME_SYSTEM>
        <PARTICIPANT_1>S1</PARTICIPANT_1>
        <PARTICIPANT_2>T1</PARTICIPANT_2>
        <ANGLE_TYPE>AZEL</ANGLE_TYPE>
      </metadata>
      <data>
        <observation><EPOCH>2024-01-01T00:00:00</EPOCH><ANGLE_1>10.0</ANGLE_2></observation>
      </data>
    </segment>
  </body>
</tdm>
