<?xml version="1.0" encoding="UTF-8"?>
<tdm xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="http://sanaregistry.org/r/ndmxml/ndmxml-1.0-master.xsd"
     id="CCSDS_TDM_VERS" version="1.0">
  <header>
    <COMMENT>X/Y mount (X east, Y north); corrections already in the data</COMMENT>
    <CREATION_DATE>2010-05-01T00:00:00</CREATION_DATE>
    <ORIGINATOR>GONIOBIAS-TEST</ORIGINATOR>
  </header>
  <body>
    <segment>
      <metadata>
        <TIME_SYSTEM>GPS</TIME_SYSTEM>
        <PARTICIPANT_1>XY-ANTENNA</PARTICIPANT_1>
        <PARTICIPANT_2>LEO-3</PARTICIPANT_2>
        <MODE>SEQUENTIAL</MODE>
        <PATH>1,2,1</PATH>
        <ANGLE_TYPE>XEYN</ANGLE_TYPE>
        <CORRECTION_ANGLE_1>0.5</CORRECTION_ANGLE_1>
        <CORRECTION_ANGLE_2>-0.25</CORRECTION_ANGLE_2>
        <CORRECTIONS_APPLIED>YES</CORRECTIONS_APPLIED>
      </metadata>
      <data>
        <COMMENT>one observable per observation</COMMENT>
        <observation>
          <EPOCH>2010-04-30T10:00:00.000</EPOCH>
          <ANGLE_1>-20.5</ANGLE_1>
        </observation>
        <observation>
          <EPOCH>2010-04-30T10:00:00.000</EPOCH>
          <ANGLE_2>30.75</ANGLE_2>
        </observation>
        <observation>
          <EPOCH>2010-04-30T10:00:00.000</EPOCH>
          <RANGE>512.25</RANGE>
        </observation>
        <observation>
          <EPOCH>2010-120T10:00:10</EPOCH>
          <ANGLE_1>-20.0</ANGLE_1>
        </observation>
        <observation>
          <EPOCH>2010-120T10:00:10</EPOCH>
          <ANGLE_2>31.0</ANGLE_2>
        </observation>
      </data>
    </segment>
  </body>
</tdm>
