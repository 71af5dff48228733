"""The messages skyloop logs, with ArduPilot's names, field names, types, units and multipliers.

Formats are copied from ArduPilot's LogStructure (AP_AHRS, AP_InertialSensor,
AP_GPS, AP_Baro, AP_Logger, ArduCopter's CTUN and its SIDS/SIDD), so MAVExplorer,
pymavlink's DFReader and ArduPilot's web tools read them as ArduPilot logs. The plane
logs CTUN in the Copter layout (ThO is the throttle, DAlt/Alt heights above home)
and, as ArduPlane in fixed-wing modes, no RATE.
"""

from __future__ import annotations

from autopilot.onboard_log.dataflash import LogFormat

__all__ = ["MESSAGES", "RCOU_CHANNELS"]

RCOU_CHANNELS = 14

MESSAGES = (
    LogFormat(64, "PARM", "QNff", "TimeUS,Name,Value,Default", "s---", "F---"),
    LogFormat(65, "MSG", "QZ", "TimeUS,Message", "s-", "F-"),
    LogFormat(66, "RCOU", "Q" + "H" * RCOU_CHANNELS,
              "TimeUS," + ",".join(f"C{i}" for i in range(1, RCOU_CHANNELS + 1)),
              "s" + "Y" * RCOU_CHANNELS, "F" + "-" * RCOU_CHANNELS),
    LogFormat(67, "BARO", "QBffcfIffB", "TimeUS,I,Alt,Press,Temp,CRt,SMS,Offset,GndTemp,Health",
              "s#mPOnsmO-", "F-00B0C?0-"),
    LogFormat(68, "GPS", "QBBIHBcLLeffffB",
              "TimeUS,I,Status,GMS,GWk,NSats,HDop,Lat,Lng,Alt,Spd,GCrs,VZ,Yaw,U",
              "s#-s-S-DUmnhnh-", "F--C-0BGGB000--"),
    LogFormat(69, "ATT", "QccccCCCCB", "TimeUS,DesRoll,Roll,DesPitch,Pitch,DesYaw,Yaw,ErrRP,ErrYaw,AEKF",
              "sddddhhdh-", "FBBBBBBBB-"),
    LogFormat(70, "RATE", "Qfffffffffffff",
              "TimeUS,RDes,R,ROut,PDes,P,POut,YDes,Y,YOut,ADes,A,AOut,AOutSlew",
              "skk-kk-kk-oo--", "F?????????BB--"),
    LogFormat(71, "IMU", "QBffffffIIfBBHH",
              "TimeUS,I,GyrX,GyrY,GyrZ,AccX,AccY,AccZ,EG,EA,T,GH,AH,GHz,AHz",
              "s#EEEooo--O--zz", "F-000000-----00"),
    LogFormat(72, "MODE", "QMBB", "TimeUS,Mode,ModeNum,Rsn", "s---", "F---"),
    LogFormat(5, "CTUN", "Qffffffefffhhf",
              "TimeUS,ThI,ABst,ThO,ThH,DAlt,Alt,BAlt,DSAlt,SAlt,TAlt,DCRt,CRt,N",
              "s----mmmmmmnnz", "F----00B000BB-"),
    LogFormat(10, "SIDD", "Qfffffffff", "TimeUS,Time,Targ,F,Gx,Gy,Gz,Ax,Ay,Az", "ss-zkkkooo",
              "F---------"),
    LogFormat(11, "SIDS", "QBfffffff", "TimeUS,Ax,Mag,FSt,FSp,TFin,TC,TR,TFout", "s--ssssss",
              "F--------"),
)
